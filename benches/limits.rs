//! Every limit hits its error quickly (issue 13): each case of the bad-spec
//! corpus (tests/corpus/bad-specs.json: 100000 cycles, anchors at 1e9 m,
//! 600 targets, a million transition phases, a 400³ search grid, …) from
//! its text to the error `cspr plan` prints (parse, validate, plan), and
//! each budget case of tests/corpus/slow-specs.json to its verdict.
//! `cargo bench --bench limits`; the bench names are the corpus names.

use criterion::{Criterion, criterion_group, criterion_main};
use serde_json::Value;
use std::hint::black_box;
use std::time::Duration;

fn corpus(name: &str) -> Value {
    let path = format!("{}/tests/corpus/{name}", env!("CARGO_MANIFEST_DIR"));
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// The text through parsing, validation, planning and the output stage's
/// checks, as `cspr plan` takes it: `true` when it ended in an error, as
/// every bad spec does (asserted once per case before it is measured).
fn refused(text: &str) -> bool {
    let Ok(spec) = cspr_plan::parse_json(text).and_then(|v| cspr_plan::validate(&v)) else {
        return true;
    };
    let Ok(prepared) = cspr_plan::prepare(&spec) else {
        return true;
    };
    let mut store = cspr_plan::output::MemoryStore::default();
    cspr_plan::output::render(&spec, "bench.json", prepared, &mut store).is_err()
}

fn limits(c: &mut Criterion) {
    let bad = corpus("bad-specs.json");
    let mut g = c.benchmark_group("limits");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(200))
        .measurement_time(Duration::from_secs(1));
    let texts = bad["specs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| (c["name"].as_str().unwrap(), c["spec"].to_string()))
        .chain(bad["texts"].as_array().unwrap().iter().map(|c| {
            (
                c["name"].as_str().unwrap(),
                c["text"].as_str().unwrap().to_string(),
            )
        }));
    for (name, text) in texts {
        assert!(refused(&text), "{name}: accepted");
        g.bench_function(name, |b| b.iter(|| black_box(refused(&text))));
    }
    let slow = corpus("slow-specs.json");
    for c in slow["specs"].as_array().unwrap() {
        let spec = cspr_plan::validate(&c["spec"]).unwrap();
        g.bench_function(c["name"].as_str().unwrap(), |b| {
            b.iter(|| black_box(cspr_plan::prepare(&spec).is_ok()))
        });
    }
    g.finish();
}

criterion_group!(benches, limits);
criterion_main!(benches);
