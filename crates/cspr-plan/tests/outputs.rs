//! The outputs of `plan` for every shipped example, read back:
//! - `mcap`: every channel's schema name and encodings, message counts
//!   against the samples, every message valid under its channel's schema.

use cspr_plan::foxglove::{
    CABLE_SAMPLE, FRAME_TRANSFORM, MESSAGE_ENCODING, SCENE_UPDATE, SCHEMA_ENCODING,
};
use cspr_plan::recording::{SCENE_RATE_HZ, TOPIC_CABLES, TOPIC_ROBOT, TOPIC_TF, TOPIC_WORKSPACE};
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::PathBuf;

fn examples() -> Vec<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples");
    let mut v: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .collect();
    v.sort();
    assert!(!v.is_empty(), "no examples in {}", dir.display());
    v
}

fn planned(path: &PathBuf) -> (cspr_plan::Planned, Value) {
    let text = std::fs::read_to_string(path).unwrap();
    let value = cspr_plan::parse_json(&text).unwrap();
    let spec = cspr_plan::validate(&value).unwrap();
    (
        cspr_plan::plan(&spec, &path.display().to_string()).unwrap(),
        value,
    )
}

mod mcap_round_trip {
    use super::*;

    #[test]
    fn every_example_reads_back_with_valid_messages() {
        for path in examples() {
            let (p, _) = planned(&path);
            let samples = p.report["samples"].as_u64().unwrap() as usize;
            let duration = p.report["duration_s"].as_f64().unwrap();
            let mut counts: BTreeMap<String, usize> = BTreeMap::new();
            let mut validators: BTreeMap<u16, jsonschema::Validator> = BTreeMap::new();
            for m in mcap::MessageStream::new(&p.mcap).unwrap() {
                let m = m.unwrap();
                let ch = &m.channel;
                let schema = ch.schema.as_ref().expect("every channel has a schema");
                assert_eq!(schema.encoding, SCHEMA_ENCODING);
                assert_eq!(ch.message_encoding, MESSAGE_ENCODING);
                let expected = match ch.topic.as_str() {
                    TOPIC_CABLES => CABLE_SAMPLE,
                    TOPIC_TF => FRAME_TRANSFORM,
                    TOPIC_ROBOT | TOPIC_WORKSPACE => SCENE_UPDATE,
                    other => panic!("unexpected topic {other}"),
                };
                assert_eq!(schema.name, expected, "{}", ch.topic);
                let validator = validators.entry(ch.id).or_insert_with(|| {
                    let s: Value = serde_json::from_slice(&schema.data).unwrap();
                    jsonschema::validator_for(&s).unwrap()
                });
                let msg: Value = serde_json::from_slice(&m.data).unwrap();
                if let Err(e) = validator.validate(&msg) {
                    panic!("{}: {} message invalid: {e}", path.display(), ch.topic);
                }
                *counts.entry(ch.topic.clone()).or_default() += 1;
            }
            let scenes = counts[TOPIC_ROBOT];
            assert_eq!(counts[TOPIC_CABLES], samples, "{}", path.display());
            assert_eq!(counts[TOPIC_WORKSPACE], 1);
            assert_eq!(
                counts[TOPIC_TF],
                scenes + 1,
                "world→base once, then one per scene"
            );
            let expected = (duration * SCENE_RATE_HZ).floor() as usize + 1;
            assert!(
                scenes.abs_diff(expected) <= 1,
                "{scenes} scenes, expected ≈{expected}"
            );
        }
    }
}
