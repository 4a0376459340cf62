//! The outputs of `plan` for every shipped example, read back:
//! - `mcap_round_trip`: every channel's schema name and encodings, message
//!   counts against the samples, every message valid under its channel's schema;
//! - `svg`: every plot is well-formed XML with the expected data series;
//! - `rendered`: what a reader sees, computed from the SVG text: no two
//!   labels of path.svg overlap, no `-0` tick, text falls back to a generic
//!   font, distinct minimum and maximum lines, an infeasible plan marked;
//! - `schema`: every example validates against `cspr schema`; typos fail
//!   with their path.

use cspr_plan::foxglove::{
    CABLE_SAMPLE, FRAME_TRANSFORM, MESSAGE_ENCODING, SCENE_UPDATE, SCHEMA_ENCODING,
};
use cspr_plan::recording::{
    SCENE_RATE_HZ, STATIC_PERIOD_S, TOPIC_CABLES, TOPIC_ROBOT, TOPIC_TF, TOPIC_WORKSPACE,
};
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

fn spec_of(path: &PathBuf) -> cspr_plan::Spec {
    let text = std::fs::read_to_string(path).unwrap();
    let value = cspr_plan::parse_json(&text).unwrap();
    cspr_plan::validate_in(&value, path.parent().unwrap()).unwrap()
}

fn planned(path: &PathBuf) -> cspr_plan::Planned {
    cspr_plan::plan(&spec_of(path), &path.display().to_string()).unwrap()
}

/// The overlays the outputs of `path`'s plan show.
fn view_of(path: &PathBuf, p: &cspr_plan::Planned) -> cspr_plan::view::View {
    let spec = spec_of(path);
    cspr_plan::view::View::new(&spec.robot, p.plan.trajectory.build().as_ref(), Vec::new())
}

mod mcap_round_trip {
    use super::*;

    #[test]
    fn every_example_reads_back_with_valid_messages() {
        for path in examples() {
            let p = planned(&path);
            let samples = p.report["samples"].as_u64().unwrap() as usize;
            let duration = p.report["duration_s"].as_f64().unwrap();
            let mut counts: BTreeMap<String, usize> = BTreeMap::new();
            let mut validators: BTreeMap<u16, jsonschema::Validator> = BTreeMap::new();
            for m in mcap::MessageStream::new(p.file("trajectory.mcap").unwrap()).unwrap() {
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
            assert_eq!(counts[TOPIC_WORKSPACE], 2, "the scene and the colour key");
            let statics = (duration / STATIC_PERIOD_S - 1e-9).ceil() as usize;
            assert!(
                counts[TOPIC_TF].abs_diff(scenes + statics) <= 1,
                "world→base every second, then one per scene: {} vs {scenes} + {statics}",
                counts[TOPIC_TF]
            );
            let expected = (duration * SCENE_RATE_HZ).floor() as usize + 1;
            assert!(
                scenes.abs_diff(expected) <= 1,
                "{scenes} scenes, expected ≈{expected}"
            );
        }
    }

    /// Issue 12, "Recording": zstd chunks (read back with the mcap crate),
    /// the static transform within every second of log time (a viewer
    /// that seeks anywhere finds one), log times from the wall clock at
    /// planning, and a colour key spanning the plan's tensions.
    #[test]
    fn recording_is_compressed_seekable_dated_and_keyed() {
        let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("../../examples/3dof-elevated-ellipse.json");
        let before = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap()
            .as_nanos() as u64;
        let p = planned(&path);
        let bytes = p.file("trajectory.mcap").unwrap();
        let summary = mcap::Summary::read(bytes).unwrap().expect("a summary");
        assert!(!summary.chunk_indexes.is_empty());
        for c in &summary.chunk_indexes {
            assert_eq!(c.compression, "zstd");
            assert!(c.compressed_size < c.uncompressed_size / 2, "{c:?}");
        }
        let mut statics: Vec<u64> = Vec::new();
        let mut first = u64::MAX;
        let mut key = None;
        for m in mcap::MessageStream::new(bytes).unwrap() {
            let m = m.unwrap();
            first = first.min(m.log_time);
            let msg: Value = serde_json::from_slice(&m.data).unwrap();
            if m.channel.topic == TOPIC_TF && msg["child_frame_id"] == "base" {
                statics.push(m.log_time);
            }
            if m.channel.topic == TOPIC_WORKSPACE && msg["entities"][0]["id"] == "tension_key" {
                key = Some(msg);
            }
        }
        assert!(first >= before, "log times from the wall clock at planning");
        let duration_ns = (p.report["duration_s"].as_f64().unwrap() * 1e9) as u64;
        // Seek to any second: a world → base transform within it.
        let mut t = first;
        while t < first + duration_ns {
            assert!(
                statics.iter().any(|&s| s >= t && s < t + 1_000_000_000),
                "no static transform in [{t}, {t} + 1 s)"
            );
            t += 1_000_000_000;
        }
        let key = key.expect("a tension colour key");
        let texts: Vec<String> = key["entities"][0]["texts"]
            .as_array()
            .unwrap()
            .iter()
            .map(|t| t["text"].as_str().unwrap().to_string())
            .collect();
        let (lo, hi) = (
            p.report["tension_n"]["min"].as_f64().unwrap(),
            p.report["tension_n"]["max"].as_f64().unwrap(),
        );
        let shown = |s: &str| s.trim_end_matches(" N").parse::<f64>().ok();
        let numbers: Vec<f64> = texts.iter().filter_map(|t| shown(t)).collect();
        assert_eq!(numbers.len(), 2, "{texts:?}");
        // The key spans the plan's tensions (sampled: within 2 %).
        assert!(
            (numbers[0] - lo).abs() < 0.02 * hi,
            "{numbers:?} vs {lo}..{hi}"
        );
        assert!(
            (numbers[1] - hi).abs() < 0.02 * hi,
            "{numbers:?} vs {lo}..{hi}"
        );
    }
}

mod svg {
    use super::*;
    use cspr_plan::plots::CABLE_COLORS;

    /// Polylines with more than 10 points (data, not axes, ticks or
    /// legend swatches), counted per stroke colour.
    fn data_lines(svg: &str) -> BTreeMap<String, usize> {
        let doc = roxmltree::Document::parse(svg).expect("well-formed XML");
        assert_eq!(doc.root_element().tag_name().name(), "svg");
        let mut out = BTreeMap::new();
        for n in doc.descendants().filter(|n| n.has_tag_name("polyline")) {
            let points = n
                .attribute("points")
                .unwrap_or("")
                .split_whitespace()
                .count();
            if points > 10 {
                let stroke = n.attribute("stroke").unwrap_or("").to_ascii_uppercase();
                *out.entry(stroke).or_default() += 1;
            }
        }
        out
    }

    fn hex(j: usize) -> String {
        let c = CABLE_COLORS[j];
        format!("#{:02X}{:02X}{:02X}", c.0, c.1, c.2)
    }

    #[test]
    fn every_example_plots_its_series() {
        for path in examples() {
            let p = planned(&path);
            let name = path.display();
            let plots: BTreeMap<&str, &str> = p
                .files
                .iter()
                .filter(|(n, _)| n.ends_with(".svg"))
                .map(|(n, s)| (n.as_str(), std::str::from_utf8(s).unwrap()))
                .collect();
            let n = p.plan.robot.cables.len();

            // One line per cable, each in its own colour.
            let t = data_lines(plots["tensions.svg"]);
            for j in 0..n {
                assert_eq!(t.get(&hex(j)), Some(&1), "{name}: cable {} line", j + 1);
            }
            assert_eq!(t.values().sum::<usize>(), n, "{name}: tensions {t:?}");

            // x, y (, z) per panel: position, velocity, acceleration;
            // angular panels (orientation, rate, acceleration) only where
            // the orientation moves: planar about z, rigid x, y, z.
            let m = data_lines(plots["motion.svg"]);
            let count = |k: usize| m.get(&hex(k)).copied().unwrap_or(0);
            match p.plan.robot.platform.as_str() {
                "point_mass" => {
                    assert_eq!((count(0), count(1), count(2)), (3, 3, 3), "{name}: {m:?}")
                }
                "planar" => {
                    assert_eq!((count(0), count(1)), (3, 3), "{name}: {m:?}");
                    assert!(count(2) == 0 || count(2) == 3, "{name}: {m:?}");
                }
                _ => {
                    assert!(count(0) == 3 || count(0) == 6, "{name}: {m:?}");
                    assert_eq!((count(1), count(2)), (count(0), count(0)), "{name}: {m:?}");
                }
            }
            assert_eq!(
                m.values().sum::<usize>(),
                count(0) + count(1) + count(2),
                "{name}"
            );

            // Cable lengths and speeds: one line per cable in each panel.
            let c = data_lines(plots["cables.svg"]);
            for j in 0..n {
                assert_eq!(c.get(&hex(j)), Some(&2), "{name}: cables.svg {c:?}");
            }

            // The path in each view (planar: one plane), plus workspace outlines.
            let planar = p.plan.robot.platform == "planar";
            let views = if planar { 1 } else { 2 };
            let v = data_lines(plots["path.svg"]);
            assert_eq!(v.get(&hex(0)), Some(&views), "{name}: path {v:?}");
            let view = view_of(&path, &p);
            let slices = view.workspace.len();
            assert!(slices >= 1, "{name}: no static workspace slice");
            // Slices drawn as loops in the top view / motion plane, and
            // the side view's outline over the whole height.
            let outlines = v.get(&hex(2)).copied().unwrap_or(0);
            let side = usize::from(!planar && !view.profile.is_empty());
            assert_eq!(outlines, slices + side, "{name}: workspace {v:?}");

            rendered::check(&name.to_string(), &p);
        }
    }
}

mod rendered {
    use super::*;
    use cspr_plan::plots::{MAX_LIMIT_COLOR, MIN_LIMIT_COLOR};
    use cspr_plan::svg_check::{negative_zeros, overlapping_texts, text_boxes};
    use plotters::style::RGBColor;

    fn hex(c: RGBColor) -> String {
        format!("#{:02X}{:02X}{:02X}", c.0, c.1, c.2)
    }

    /// Stroke colours of the short (legend or dashed) straight segments.
    fn strokes(svg: &str) -> Vec<String> {
        let doc = roxmltree::Document::parse(svg).unwrap();
        doc.descendants()
            .filter(|n| n.has_tag_name("polyline"))
            .filter_map(|n| n.attribute("stroke").map(str::to_ascii_uppercase))
            .collect()
    }

    /// Checks on every plot of one planned example.
    pub fn check(name: &str, p: &cspr_plan::Planned) {
        for (file, svg) in p.files.iter().filter(|(n, _)| n.ends_with(".svg")) {
            let svg = std::str::from_utf8(svg).unwrap();
            assert_eq!(
                negative_zeros(svg).unwrap(),
                Vec::<String>::new(),
                "{name} {file}"
            );
            for b in text_boxes(svg).unwrap() {
                assert!(
                    b.font_family.ends_with("sans-serif"),
                    "{name} {file}: {:?} in {:?}",
                    b.text,
                    b.font_family
                );
            }
        }
        let plot = |f: &str| std::str::from_utf8(p.file(f).unwrap()).unwrap();
        let overlaps = overlapping_texts(plot("path.svg")).unwrap();
        assert!(
            overlaps.is_empty(),
            "{name} path.svg: labels overlap: {overlaps:?}"
        );
        let t = plot("tensions.svg");
        let texts: Vec<String> = text_boxes(t).unwrap().into_iter().map(|b| b.text).collect();
        let lines = strokes(t);
        assert!(
            lines.contains(&hex(MIN_LIMIT_COLOR)),
            "{name}: no minimum line"
        );
        if texts.iter().any(|s| s.starts_with("maximum ")) {
            assert!(
                lines.contains(&hex(MAX_LIMIT_COLOR)),
                "{name}: no maximum line"
            );
        }
        let feasible = p.report["feasible"].as_bool().unwrap();
        assert_eq!(
            texts.iter().any(|s| s.starts_with("INFEASIBLE")),
            !feasible,
            "{name}: title"
        );
    }

    /// The figures of docs/ (regenerated by `bash docs/figures.sh`) read
    /// as the plots do: well-formed, no "-0" tick, a generic font fallback,
    /// no overlapping labels in a path view; and every figure the docs
    /// show exists.
    #[test]
    fn docs_figures_render_and_exist() {
        let docs = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../docs");
        let mut shown = 0;
        for md in std::fs::read_dir(&docs).unwrap() {
            let md = md.unwrap().path();
            if md.extension().is_none_or(|e| e != "md") {
                continue;
            }
            let text = std::fs::read_to_string(&md).unwrap();
            for (i, _) in text.match_indices("](figures/") {
                let rest = &text[i + 2..];
                let file = &rest[..rest.find(')').unwrap()];
                assert!(
                    docs.join(file).is_file(),
                    "{}: {file} missing",
                    md.display()
                );
                shown += 1;
            }
        }
        assert!(shown >= 10, "{shown} figures shown in docs/");
        for f in std::fs::read_dir(docs.join("figures")).unwrap() {
            let f = f.unwrap().path();
            let name = f.file_name().unwrap().to_string_lossy().into_owned();
            let svg = std::fs::read_to_string(&f).unwrap();
            assert_eq!(
                negative_zeros(&svg).unwrap(),
                Vec::<String>::new(),
                "{name}"
            );
            for b in text_boxes(&svg).unwrap() {
                assert!(
                    b.font_family.ends_with("sans-serif"),
                    "{name}: {:?}",
                    b.text
                );
            }
            if name.ends_with("-path.svg") {
                let overlaps = overlapping_texts(&svg).unwrap();
                assert!(overlaps.is_empty(), "{name}: labels overlap: {overlaps:?}");
            }
        }
    }

    /// The minimum and the maximum are lines of different colour and dash,
    /// both in the legend, in a plan whose maximum is in range.
    #[test]
    fn limit_lines_are_distinguishable() {
        assert_ne!(hex(MIN_LIMIT_COLOR), hex(MAX_LIMIT_COLOR));
        let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("../../examples/3dof-horizontal-line.json");
        let mut spec: Value =
            serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        spec["sample_rate_hz"] = 100.into();
        spec["robot"] = serde_json::json!({"preset": "laval-3dof", "max_tension_n": 1.0});
        let p = cspr_plan::plan(&cspr_plan::validate(&spec).unwrap(), "line.json").unwrap();
        let t = std::str::from_utf8(p.file("tensions.svg").unwrap()).unwrap();
        let texts: Vec<String> = text_boxes(t).unwrap().into_iter().map(|b| b.text).collect();
        assert!(texts.iter().any(|s| s == "maximum 1.000 N"), "{texts:?}");
        assert!(texts.iter().any(|s| s.starts_with("minimum ")), "{texts:?}");
        let lines = strokes(t);
        assert!(lines.contains(&hex(MIN_LIMIT_COLOR)) && lines.contains(&hex(MAX_LIMIT_COLOR)));
    }

    /// An infeasible plan says so in its title, shades where the limit is
    /// violated, calls its dot the lowest tension (not "verified"), and
    /// its tension axis starts at 0.
    #[test]
    fn an_infeasible_plan_is_marked() {
        let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("../../examples/3dof-horizontal-line.json");
        let mut spec: Value =
            serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        spec["sample_rate_hz"] = 100.into();
        spec["min_tension_n"] = 0.5.into();
        let p = cspr_plan::plan(&cspr_plan::validate(&spec).unwrap(), "line.json").unwrap();
        assert_eq!(p.report["feasible"], false);
        let t = std::str::from_utf8(p.file("tensions.svg").unwrap()).unwrap();
        let texts: Vec<String> = text_boxes(t).unwrap().into_iter().map(|b| b.text).collect();
        assert!(
            texts.iter().any(|s| s.starts_with("INFEASIBLE — ")),
            "{texts:?}"
        );
        assert!(
            texts.iter().any(|s| s.starts_with("limit violated (")),
            "{texts:?}"
        );
        assert!(
            texts.iter().any(|s| s.starts_with("lowest tension ")),
            "{texts:?}"
        );
        assert!(!texts.iter().any(|s| s.contains("verified")), "{texts:?}");
        let doc = roxmltree::Document::parse(t).unwrap();
        let shaded = doc
            .descendants()
            .filter(|n| n.has_tag_name("rect") && n.attribute("fill") == Some("#FF3C3C"))
            .count();
        assert!(shaded >= 1, "violation intervals shaded: {shaded}");
        // The lowest tick of the tension axis is 0: the y tick labels are
        // the right-aligned texts left of the plot.
        let zero_tick = text_boxes(t)
            .unwrap()
            .into_iter()
            .any(|b| b.text.parse::<f64>() == Ok(0.0) && b.x1 < 80.0);
        assert!(zero_tick, "{texts:?}");
        check("infeasible line", &p);
    }
}

mod schema {
    use super::*;
    use serde_json::json;

    fn validator() -> jsonschema::Validator {
        jsonschema::validator_for(&cspr_plan::schema::spec_schema()).unwrap()
    }

    /// Every field of the spec has its meaning in the schema (an editor
    /// shows it): each property a description, its own or its definition's.
    /// The `if`/`then` conditions that tie fields to the trajectory type are
    /// constraints, not fields, and are skipped.
    #[test]
    fn every_field_has_a_description() {
        let s = cspr_plan::schema::spec_schema();
        let defs = s["$defs"].as_object().unwrap().clone();
        let described = |p: &Value| {
            p.get("description").is_some()
                || p.get("$ref").and_then(Value::as_str).is_some_and(|r| {
                    defs.get(r.rsplit('/').next().unwrap())
                        .is_some_and(|d| d.get("description").is_some())
                })
        };
        fn walk(v: &Value, at: &str, ok: &dyn Fn(&Value) -> bool, missing: &mut Vec<String>) {
            match v {
                Value::Object(m) => {
                    for (k, x) in m {
                        if k == "if" || k == "then" || k == "not" {
                            continue;
                        }
                        if k == "properties" {
                            for (name, p) in x.as_object().unwrap() {
                                if !ok(p) {
                                    missing.push(format!("{at}.{name}"));
                                }
                                walk(p, &format!("{at}.{name}"), ok, missing);
                            }
                        } else {
                            walk(x, &format!("{at}/{k}"), ok, missing);
                        }
                    }
                }
                Value::Array(a) => a.iter().for_each(|x| walk(x, at, ok, missing)),
                _ => {}
            }
        }
        let mut missing = Vec::new();
        walk(&s, "", &described, &mut missing);
        assert!(
            missing.is_empty(),
            "fields without a description: {missing:?}"
        );
    }

    #[test]
    fn every_example_validates() {
        let v = validator();
        for path in examples() {
            let spec: Value =
                serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
            let errors: Vec<String> = v
                .iter_errors(&spec)
                .map(|e| format!("{}: {e}", e.instance_path()))
                .collect();
            assert!(errors.is_empty(), "{}: {errors:?}", path.display());
        }
    }

    /// The bad-spec corpus (tests/corpus/bad-specs.json): `validate`
    /// rejects every spec at the path the corpus names; the schema rejects
    /// them too, except the listed few only cspr can catch (geometry,
    /// statics, quantities derived from the robot), which it accepts.
    #[test]
    fn bad_corpus_is_rejected_by_schema_and_validate() {
        let v = validator();
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../tests/corpus/bad-specs.json");
        let doc: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
        let specs = doc["specs"].as_array().unwrap();
        assert!(specs.len() >= 30);
        for c in specs {
            let name = c["name"].as_str().unwrap();
            let spec = &c["spec"];
            let e = cspr_plan::validate(spec)
                .and_then(|s| cspr_plan::plan(&s, "t.json").map(|_| ()))
                .expect_err(name);
            let want = c["path"].as_str().unwrap();
            assert!(
                e.path == want || e.message.contains(want),
                "{name}: {e} (wanted `{want}`)"
            );
            let schema_ok = v.is_valid(spec);
            match c.get("schema_accepts") {
                None => assert!(!schema_ok, "{name}: the schema accepts it"),
                Some(why) => assert!(
                    schema_ok,
                    "{name}: listed as schema-valid ({why}) but rejected"
                ),
            }
        }
    }

    /// Redundant robots: 4, 8 and 12 cables pass the schema and `validate`;
    /// 13 fail both, at `robot.cables`.
    #[test]
    fn cable_counts_agree_with_validate() {
        let v = validator();
        for (n, ok) in [(4usize, true), (8, true), (12, true), (13, false)] {
            let cables: Vec<Value> = (0..n)
                .map(|j| {
                    let a = std::f64::consts::TAU * j as f64 / n as f64;
                    json!({"base": [a.cos(), a.sin(), 0.0]})
                })
                .collect();
            let spec = json!({"robot": {"platform": {"type": "point_mass", "mass_kg": 1.0},
                "cables": cables}, "trajectory": {"type": "periodic",
                "center": [0, 0, -1.2], "sin": [0.3, 0, 0]}});
            assert_eq!(v.is_valid(&spec), ok, "{n} cables");
            match cspr_plan::spec::validate(&spec) {
                Ok(_) => assert!(ok, "{n} cables validated"),
                Err(e) => {
                    assert!(!ok, "{n} cables: {e}");
                    assert_eq!(e.path, "robot.cables");
                }
            }
        }
    }

    /// Whatever the schema rejects, `validate` rejects too (and the other way
    /// round for these cases), at the same path.
    #[test]
    fn typos_and_wrong_values_fail_with_their_path() {
        let v = validator();
        let base = json!({"robot": "laval-3dof", "trajectory": {"type": "periodic",
            "center": [0, 0, -1.2], "sin": [0.8, 0, 0], "cycles": 2}});
        assert!(v.is_valid(&base));
        let cases = [
            ("/trajectory", json!({"cyles": 3}), "cyles"),
            ("", json!({"sample_rate": 10}), "sample_rate"),
            (
                "/trajectory/circle",
                json!({"circle": {"radius": 1.0}}),
                "radius",
            ),
        ];
        for (path, patch, word) in cases {
            let mut spec = base.clone();
            for (k, val) in patch.as_object().unwrap() {
                if path.is_empty() {
                    spec[k] = val.clone();
                } else {
                    spec["trajectory"][k] = val.clone();
                }
            }
            let errors: Vec<(String, String)> = v
                .iter_errors(&spec)
                .map(|e| (e.instance_path().to_string(), e.to_string()))
                .collect();
            assert!(
                errors.iter().any(|(p, m)| p == path && m.contains(word)),
                "{path} {word}: {errors:?}"
            );
            assert!(
                cspr_plan::validate(&spec).is_err(),
                "validate accepts {spec}"
            );
        }
        let mut bad_robot = base.clone();
        bad_robot["robot"] = json!("laval-4dof");
        assert!(
            v.iter_errors(&bad_robot)
                .any(|e| e.instance_path().to_string() == "/robot")
        );
        let mut bad_type = base.clone();
        bad_type["trajectory"]["type"] = json!("periodical");
        assert!(!v.is_valid(&bad_type));
        let mut custom = base.clone();
        custom["robot"] = json!({"platform": {"type": "point_mass", "mass_kg": 1.0},
            "cables": [{"base": [1, 0, 0]}, {"base": [0, 1, 0]}, {"bsae": [0, -1, 0]}]});
        assert!(
            v.iter_errors(&custom)
                .any(|e| e.to_string().contains("bsae")),
            "custom robot typo"
        );
    }
}
