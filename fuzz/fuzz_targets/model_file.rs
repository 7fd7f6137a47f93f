//! Model-file loading of arbitrary bytes: `grp_core::Grp::from_json` (one model) and
//! `grp_jobs::model_file::ModelPair::from_json` (the hip + knee file `grp train` writes) return
//! an error or a model, never panic; a model that loads writes itself back and loads again.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(m) = grp_core::Grp::from_json(text) {
        let again = grp_core::Grp::from_json(&m.to_json()).expect("a loaded model round-trips");
        assert_eq!(again.content_hash(), m.content_hash());
    }
    if let Ok(p) = grp_jobs::model_file::ModelPair::from_json(text) {
        let again = grp_jobs::model_file::ModelPair::from_json(&p.to_json())
            .expect("a loaded model pair round-trips");
        assert_eq!(again.content_hash(), p.content_hash());
    }
});
