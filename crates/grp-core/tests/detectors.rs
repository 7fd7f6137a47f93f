//! A switch detector replaced by hand (`Grp::set_rp_weights` + `Grp::set_rp_bias`): under the
//! latched rule the model hands over exactly where the written rule says, and bad arguments are
//! refused without changing the model.

use grp_core::{Grp, GrpConfig, GrpError, InputNormalisation, LayerValues, ResponsibilityRule};

#[test]
fn a_hand_written_detector_switches_where_its_rule_says() {
    let cfg = GrpConfig {
        layers: 2,
        inputs: 2,
        responsibility: ResponsibilityRule::Latched,
        input_normalisation: InputNormalisation::None,
        target_scale: 1.0,
        ..GrpConfig::default()
    }
    .validate()
    .unwrap();
    let mut model = Grp::new(&cfg, 3);
    // G⁰ = x₀, G¹ = −x₀; the detector of layer 1 reads x₁ alone and fires above 0.5.
    model
        .set_generator_weights(0, &[1.0, 0.0, 0.0, 0.0])
        .unwrap();
    model
        .set_generator_weights(1, &[-1.0, 0.0, 0.0, 0.0])
        .unwrap();
    model.set_rp_weights(1, &[0.0, 0.0, 0.0, 1.0]).unwrap();
    model.set_rp_bias(1, -0.5).unwrap();
    assert_eq!(model.rp_bias(1), -0.5);
    let mut v = LayerValues::for_model(&model);
    // x₁ rises past 0.5 at step 6 and falls back: the latch keeps layer 1.
    let x1 = [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.2, 0.0];
    let out: Vec<f64> = x1
        .iter()
        .map(|&x1| {
            model.forward(&[2.0, x1], &mut v).unwrap();
            v.total
        })
        .collect();
    assert_eq!(out, [2.0, 2.0, 2.0, 2.0, 2.0, 2.0, -2.0, -2.0, -2.0, -2.0]);

    let before = model.clone();
    assert!(matches!(
        model.set_rp_bias(2, 0.0),
        Err(GrpError::ShapeMismatch { .. })
    ));
    assert!(matches!(
        model.set_rp_bias(1, f64::NAN),
        Err(GrpError::NonFinite { .. })
    ));
    assert_eq!(model, before);

    // The other rules have no intercepts.
    let per_step = GrpConfig {
        layers: 2,
        ..GrpConfig::per_step()
    };
    let mut softmax = Grp::new(&per_step.validate().unwrap(), 1);
    assert!(matches!(
        softmax.set_rp_bias(1, 0.5),
        Err(GrpError::InvalidData { .. })
    ));
    softmax.set_rp_bias(1, 0.0).unwrap();
}
