//! The GRP model: per-layer generator and RP weights, normalisation, γ; inference.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use crate::GrpError;
use crate::config::{GrpConfig, ValidConfig};
use crate::unit::{self, MAX_EXPONENT};

/// Hint attached to overflow and non-finite errors.
pub(crate) const HINT: &str =
    "lower mu / mu_rp or init_std, or set input_normalisation = \"maxabs\"";

/// A GRP model: m layers of (generator, responsibility predictor), each an n×n multiplicative
/// unit, plus the normalisation it was trained with and the current γ.
///
/// All weights act on *normalised* inputs `x_i / input_scale_i` and predict the *scaled* target
/// `r / target_scale`; [`Grp::forward`] and [`Grp::predict`] take and return physical units.
/// Serialises as the model file of [`Grp::to_json`].
#[derive(Clone, Debug, PartialEq)]
pub struct Grp {
    pub(crate) config: GrpConfig,
    pub(crate) input_scale: Vec<f64>,
    pub(crate) inv_input_scale: Vec<f64>,
    /// m·n² generator weights, layer-major, each layer's matrix **column-major**
    /// (`gen_w[k n² + j n + i] = W^k_ij`, the layout of the kernels in `unit`).
    pub(crate) gen_w: Vec<f64>,
    /// m·n² RP weights, laid out like `gen_w`.
    pub(crate) rp_w: Vec<f64>,
    /// Per layer, the intercept c^k of the switch detector `σ(w b^k + c^k)` (latched rule
    /// only; 0 and unused under the other rules).
    pub(crate) rp_bias: Vec<f64>,
    pub(crate) gamma: f64,
    pub(crate) episodes_trained: usize,
}

/// [`Grp::forward_scaled`] as an operation for [`pulp::Arch::dispatch`] (see `unit::arch`).
struct Forward<'a> {
    model: &'a Grp,
    xn: &'a [f64],
    exps: &'a mut [f64],
    g: &'a mut [f64],
    b: &'a mut [f64],
    sig: &'a mut [f64],
    pi: &'a mut [f64],
    latch: &'a mut usize,
}

impl pulp::WithSimd for Forward<'_> {
    type Output = Result<f64, GrpError>;

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, simd: S) -> Self::Output {
        let Forward {
            model,
            xn,
            exps,
            g,
            b,
            sig,
            pi,
            latch,
        } = self;
        for k in 0..model.layers() {
            let w = model.generator_storage(k);
            g[k] = unit::eval(simd, w, xn, exps).map_err(|s| overflow(k, "generator", s))?;
            let r = model.rp_storage(k);
            b[k] = unit::eval(simd, r, xn, exps).map_err(|s| overflow(k, "rp", s))?;
        }
        let c = &model.config;
        unit::responsibilities(
            c.responsibility,
            c.rp_slope,
            (b, &model.rp_bias),
            sig,
            pi,
            latch,
        );
        Ok(g.iter().zip(pi.iter()).map(|(g, p)| g * p).sum())
    }
}

/// Per-layer values of one forward pass, in physical units, and the state a model with memory
/// carries from step to step of one swing. Reuse one across the steps of a swing: after the
/// first call [`Grp::forward`] does not allocate. At the start of each new swing, call
/// [`LayerValues::reset`] (or make a new one): under [`crate::ResponsibilityRule::Latched`] the
/// layer in charge only advances within a swing.
///
/// Clones and comparisons cover the values, not the scratch buffers the forward pass keeps
/// inside (a clone is three allocations, e.g. one per step of a recorded swing).
#[derive(Debug, Default)]
pub struct LayerValues {
    /// `G^k` per layer, physical units (target unit, e.g. N·m).
    pub generator: Vec<f64>,
    /// RP activation `b^k` per layer (dimensionless).
    pub rp_activation: Vec<f64>,
    /// Responsibility per layer as it weights the output under the model's rule: `σ(w b^k)`
    /// (sigmoid), normalised sigmoids, or the softmax.
    pub responsibility: Vec<f64>,
    /// Output `Σ_k G^k π^k`, physical units.
    pub total: f64,
    /// The layer in charge under the latched rule (0 at a swing's start; 0 under other rules).
    pub latched: usize,
    xn: Vec<f64>,
    exps: Vec<f64>,
    sig: Vec<f64>,
}

impl Clone for LayerValues {
    fn clone(&self) -> Self {
        Self {
            generator: self.generator.clone(),
            rp_activation: self.rp_activation.clone(),
            responsibility: self.responsibility.clone(),
            total: self.total,
            latched: self.latched,
            ..Self::default()
        }
    }
}

impl PartialEq for LayerValues {
    fn eq(&self, other: &Self) -> bool {
        self.generator == other.generator
            && self.rp_activation == other.rp_activation
            && self.responsibility == other.responsibility
            && self.total == other.total
            && self.latched == other.latched
    }
}

impl LayerValues {
    /// Buffers for an m-layer model.
    pub fn new(m: usize) -> Self {
        Self {
            generator: vec![0.0; m],
            rp_activation: vec![0.0; m],
            responsibility: vec![0.0; m],
            total: 0.0,
            latched: 0,
            xn: Vec::new(),
            exps: Vec::new(),
            sig: vec![0.0; m],
        }
    }

    /// Buffers sized for `model`, so that even the first [`Grp::forward`] does not allocate.
    pub fn for_model(model: &Grp) -> Self {
        let mut v = Self::new(model.layers());
        v.xn = vec![0.0; model.inputs()];
        v.exps = vec![0.0; 2 * model.inputs()];
        v
    }

    /// Starts a new swing: forgets the state carried from the previous steps.
    pub fn reset(&mut self) {
        self.latched = 0;
    }
}

pub(crate) fn check_len(what: &str, expected: usize, found: usize) -> Result<(), GrpError> {
    if expected == found {
        Ok(())
    } else {
        Err(GrpError::ShapeMismatch {
            what: what.to_owned(),
            expected,
            found,
        })
    }
}

pub(crate) fn check_inputs(x: &[f64], n: usize) -> Result<(), GrpError> {
    check_len("input vector", n, x.len())?;
    if let Some(i) = x.iter().position(|v| !v.is_finite()) {
        return Err(GrpError::NonFinite {
            what: format!("input x[{i}] = {}", x[i]),
            episode: None,
            sample: None,
            layer: None,
            hint: "inputs must be finite; detect a diverged simulation before calling the model",
        });
    }
    Ok(())
}

impl Grp {
    /// A fresh model: weights `N(0, init_std²)`, input scales 1, γ = γ_0.
    ///
    /// Layer k draws its generator then its RP weights from `ChaCha8Rng::seed_from_u64(seed)` on
    /// stream `k + 1`, so layers start different, and layer k's start does not depend on m.
    pub fn new(cfg: &ValidConfig, seed: u64) -> Grp {
        let c = cfg.config().clone();
        let (m, n) = (c.layers, c.inputs);
        let nn = n * n;
        // `validate` guarantees a finite, non-negative std.
        let normal = Normal::new(0.0, c.init_std).unwrap_or_else(|_| unreachable!());
        let mut gen_w = vec![0.0; m * nn];
        let mut rp_w = vec![0.0; m * nn];
        for k in 0..m {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            rng.set_stream(k as u64 + 1);
            // Drawn in row-major order (W_00, W_01, …), stored column-major.
            for dst in [&mut gen_w, &mut rp_w] {
                for ij in 0..nn {
                    dst[k * nn + (ij % n) * n + ij / n] = normal.sample(&mut rng);
                }
            }
        }
        Grp {
            gamma: c.gamma0,
            config: c,
            input_scale: vec![1.0; n],
            inv_input_scale: vec![1.0; n],
            gen_w,
            rp_w,
            rp_bias: vec![0.0; m],
            episodes_trained: 0,
        }
    }

    /// Number of layers m.
    pub fn layers(&self) -> usize {
        self.config.layers
    }
    /// Input width n.
    pub fn inputs(&self) -> usize {
        self.config.inputs
    }
    /// The configuration the model was built (and trained) with.
    pub fn config(&self) -> &GrpConfig {
        &self.config
    }
    /// Current γ of the reference responsibility (γ_0 βᵉ after e episodes, capped).
    pub fn gamma(&self) -> f64 {
        self.gamma
    }
    /// Episodes trained so far.
    pub fn episodes_trained(&self) -> usize {
        self.episodes_trained
    }
    /// Per-input scales (inputs are divided by them before the units).
    pub fn input_scale(&self) -> &[f64] {
        &self.input_scale
    }
    /// Target scale (outputs of the units are multiplied by it).
    pub fn target_scale(&self) -> f64 {
        self.config.target_scale
    }

    /// [`GrpConfig::residual`] of a scaled prediction `g` of the scaled target `t`.
    ///
    /// [`GrpConfig::residual`]: crate::GrpConfig::residual
    #[inline]
    pub(crate) fn scaled_residual(&self, t: f64, g: f64) -> f64 {
        self.config.residual(t, g, self.config.target_scale)
    }

    fn nn(&self) -> usize {
        self.inputs() * self.inputs()
    }

    /// Generator weights of layer k (a row-major copy of the n×n matrix, `W[i*n + j]`, acting
    /// on normalised inputs). Panics if `k >= layers()`.
    pub fn generator_weights(&self, k: usize) -> Vec<f64> {
        unit::transposed(self.generator_storage(k), self.inputs())
    }
    /// The intercept c^k of layer k's switch detector `σ(w b^k + c^k)` (latched rule; 0 under
    /// the other rules, which have none). Panics if `k >= layers()`.
    pub fn rp_bias(&self, k: usize) -> f64 {
        self.rp_bias[k]
    }

    /// RP weights of layer k (a row-major copy of the n×n matrix). Panics if `k >= layers()`.
    pub fn rp_weights(&self, k: usize) -> Vec<f64> {
        unit::transposed(self.rp_storage(k), self.inputs())
    }
    /// Layer k's generator matrix as stored (column-major).
    pub(crate) fn generator_storage(&self, k: usize) -> &[f64] {
        let nn = self.nn();
        &self.gen_w[k * nn..(k + 1) * nn]
    }
    /// Layer k's RP matrix as stored (column-major).
    pub(crate) fn rp_storage(&self, k: usize) -> &[f64] {
        let nn = self.nn();
        &self.rp_w[k * nn..(k + 1) * nn]
    }

    /// Refuses a layer index the model does not have.
    fn check_layer(&self, k: usize) -> Result<(), GrpError> {
        if k >= self.layers() {
            return Err(GrpError::ShapeMismatch {
                what: format!("layer index {k} (model has {} layers)", self.layers()),
                expected: self.layers(),
                found: k,
            });
        }
        Ok(())
    }

    fn set_weights(&mut self, rp: bool, k: usize, w: &[f64]) -> Result<(), GrpError> {
        self.check_layer(k)?;
        let nn = self.nn();
        check_len("weight matrix", nn, w.len())?;
        if w.iter().any(|v| !v.is_finite()) {
            return Err(GrpError::NonFinite {
                what: "weight given to set_*_weights".into(),
                episode: None,
                sample: None,
                layer: Some(k),
                hint: "weights must be finite",
            });
        }
        let n = self.inputs();
        let dst = if rp { &mut self.rp_w } else { &mut self.gen_w };
        dst[k * nn..(k + 1) * nn].copy_from_slice(&unit::transposed(w, n));
        Ok(())
    }

    /// Replaces the generator weights of layer k (n×n row-major, finite).
    pub fn set_generator_weights(&mut self, k: usize, w: &[f64]) -> Result<(), GrpError> {
        self.set_weights(false, k, w)
    }
    /// Replaces the RP weights of layer k (n×n row-major, finite).
    pub fn set_rp_weights(&mut self, k: usize, w: &[f64]) -> Result<(), GrpError> {
        self.set_weights(true, k, w)
    }

    /// Sets the intercept c^k of layer k's switch detector `σ(w b^k + c^k)` (finite; only the
    /// latched rule has intercepts, the others take 0); with [`Grp::set_rp_weights`] it
    /// replaces a detector, e.g. by a hand-written switch rule.
    pub fn set_rp_bias(&mut self, k: usize, c: f64) -> Result<(), GrpError> {
        self.check_layer(k)?;
        if !c.is_finite() {
            return Err(GrpError::NonFinite {
                what: "intercept given to set_rp_bias".into(),
                episode: None,
                sample: None,
                layer: Some(k),
                hint: "the intercept must be finite",
            });
        }
        let rule = self.config.responsibility;
        if rule != crate::ResponsibilityRule::Latched && c != 0.0 {
            return Err(GrpError::InvalidData {
                sequence: None,
                reason: format!(
                    "intercept {c} for layer {k}: only the latched responsibility rule has \
                     intercepts; this model's rule is {}",
                    serde_json::to_string(&rule).unwrap_or_default()
                ),
            });
        }
        self.rp_bias[k] = c;
        Ok(())
    }

    /// Sets γ (finite, > 0), e.g. to continue training or to evaluate reference
    /// responsibilities at a chosen sharpness.
    pub fn set_gamma(&mut self, gamma: f64) -> Result<(), GrpError> {
        if !(gamma.is_finite() && gamma > 0.0) {
            return Err(GrpError::InvalidData {
                sequence: None,
                reason: format!("gamma = {gamma} must be finite and > 0"),
            });
        }
        self.gamma = gamma;
        Ok(())
    }

    /// Sets the per-input scales (positive, finite, length n).
    pub fn set_input_scale(&mut self, scale: &[f64]) -> Result<(), GrpError> {
        check_len("input_scale", self.inputs(), scale.len())?;
        if let Some(i) = scale.iter().position(|s| !(s.is_finite() && *s > 0.0)) {
            return Err(GrpError::InvalidData {
                sequence: None,
                reason: format!("input_scale[{i}] = {} must be finite and > 0", scale[i]),
            });
        }
        self.input_scale.copy_from_slice(scale);
        for (inv, s) in self.inv_input_scale.iter_mut().zip(scale) {
            *inv = 1.0 / s;
        }
        Ok(())
    }

    /// Forward pass on normalised input `xn`, scaled units. Fills `g`, `b`, `sig`, `pi`;
    /// returns the scaled output. `exps` is scratch of length 2n (overwritten per unit). `latch`
    /// is the latched rule's layer in charge, advanced by this step.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn forward_scaled(
        &self,
        xn: &[f64],
        exps: &mut [f64],
        g: &mut [f64],
        b: &mut [f64],
        sig: &mut [f64],
        pi: &mut [f64],
        latch: &mut usize,
    ) -> Result<f64, GrpError> {
        unit::arch().dispatch(Forward {
            model: self,
            xn,
            exps,
            g,
            b,
            sig,
            pi,
            latch,
        })
    }

    /// Forward pass: per-layer `G^k` (physical units), `b^k`, `π^k` and the output
    /// `Σ G^k π^k` (physical units) for physical input `x` (length n), as the next step of the
    /// swing whose state `out` carries (see [`LayerValues`]). No allocation once `out` has been
    /// used with this model (or was built by [`LayerValues::for_model`]). On error the carried
    /// state is unchanged.
    ///
    /// Errors: [`GrpError::ShapeMismatch`] (x or `out` sized wrong), [`GrpError::NonFinite`]
    /// (input or output), [`GrpError::Overflow`] (an exponent above [`MAX_EXPONENT`]).
    pub fn forward(&self, x: &[f64], out: &mut LayerValues) -> Result<(), GrpError> {
        let (m, n) = (self.layers(), self.inputs());
        check_inputs(x, n)?;
        check_len("LayerValues (layers)", m, out.generator.len())?;
        check_len("LayerValues (layers)", m, out.rp_activation.len())?;
        check_len("LayerValues (layers)", m, out.responsibility.len())?;
        out.xn.resize(n, 0.0);
        out.exps.resize(2 * n, 0.0);
        out.sig.resize(m, 0.0);
        for ((xn, &xi), &inv) in out.xn.iter_mut().zip(x).zip(&self.inv_input_scale) {
            *xn = xi * inv;
        }
        let mut latch = out.latched;
        let y = self.forward_scaled(
            &out.xn,
            &mut out.exps,
            &mut out.generator,
            &mut out.rp_activation,
            &mut out.sig,
            &mut out.responsibility,
            &mut latch,
        )?;
        let ts = self.config.target_scale;
        for g in &mut out.generator {
            *g *= ts;
        }
        out.total = y * ts;
        if !out.total.is_finite() {
            return Err(GrpError::NonFinite {
                what: "model output".into(),
                episode: None,
                sample: None,
                layer: None,
                hint: HINT,
            });
        }
        out.latched = latch;
        Ok(())
    }

    /// The output `Σ G^k π^k` (physical units) for physical input `x`, as the first step of a
    /// swing. Allocates its scratch; use [`Grp::forward`] in loops and for swings.
    pub fn predict(&self, x: &[f64]) -> Result<f64, GrpError> {
        let mut v = LayerValues::for_model(self);
        self.forward(x, &mut v)?;
        Ok(v.total)
    }
}

/// The overflow error of unit `unit` of layer `layer` (exponent `s`), its place to be filled in.
pub(crate) fn overflow(layer: usize, unit: &'static str, s: f64) -> GrpError {
    GrpError::Overflow {
        episode: None,
        sample: None,
        sequence: None,
        step: None,
        layer,
        unit,
        exponent: s,
        bound: MAX_EXPONENT,
        hint: HINT,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::GrpConfig;
    use pulp::WithSimd;

    /// The forward pass gives the same bits with the portable code and the detected
    /// instruction set.
    #[test]
    fn forward_is_the_same_on_every_instruction_set() {
        for base in [GrpConfig::default(), GrpConfig::per_step()] {
            let cfg = GrpConfig { layers: 4, ..base }.validate().unwrap();
            let model = Grp::new(&cfg, 3);
            let n = model.inputs();
            let xn: Vec<f64> = (0..n).map(|i| 0.8 - 0.3 * i as f64).collect();
            let run = |portable: bool| {
                let (mut g, mut b, mut sig, mut pi) =
                    (vec![0.0; 4], vec![0.0; 4], vec![0.0; 4], vec![0.0; 4]);
                let mut exps = vec![0.0; 2 * n];
                let mut latch = 0;
                let op = Forward {
                    latch: &mut latch,
                    model: &model,
                    xn: &xn,
                    exps: &mut exps,
                    g: &mut g,
                    b: &mut b,
                    sig: &mut sig,
                    pi: &mut pi,
                };
                let y = if portable {
                    op.with_simd(pulp::Scalar::new())
                } else {
                    unit::arch().dispatch(op)
                };
                let mut all = vec![y.unwrap()];
                all.extend(g.iter().chain(&b).chain(&pi));
                all.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
            };
            assert_eq!(run(true), run(false));
        }
    }

    /// A clone carries the values (equal to the original) but none of the scratch buffers.
    #[test]
    fn layer_values_clone_the_values_only() {
        let cfg = GrpConfig::default().validate().unwrap();
        let model = Grp::new(&cfg, 1);
        let mut v = LayerValues::for_model(&model);
        model.forward(&[0.1; 8], &mut v).unwrap();
        let c = v.clone();
        assert_eq!(c, v);
        assert_eq!(c.generator, v.generator);
        assert_eq!(c.total.to_bits(), v.total.to_bits());
        assert_eq!(
            (c.xn.capacity(), c.exps.capacity(), c.sig.capacity()),
            (0, 0, 0)
        );
        let mut other = c.clone();
        other.responsibility[0] += 1.0;
        assert_ne!(other, v);
    }
}
