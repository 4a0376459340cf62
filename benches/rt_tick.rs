//! One tick of the real-time loop without the IO: evaluate the program in
//! closed form, cable kinematics, conversion to winch counts, and the
//! serial frame encoding (target ≤ 2 µs), for the 3-DOF and 6-DOF examples.

use criterion::{Criterion, criterion_group, criterion_main};
use cspr_rt::program::Program;
use cspr_rt::protocol::frame::{self, MAX_FRAME, Message};
use cspr_rt::runner;
use cspr_rt::transport::Setpoint;
use std::hint::black_box;
use std::path::Path;

fn program(example: &str) -> Program {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("examples")
        .join(example);
    let text = std::fs::read_to_string(&path).unwrap();
    let spec = cspr_plan::spec::validate(&cspr_plan::spec::parse_json(&text).unwrap()).unwrap();
    let planned = cspr_plan::plan(&spec, example).unwrap();
    let loaded = cspr_rt::session::from_doc(planned.plan, None).unwrap();
    // No stop grid: only the main trajectory is evaluated per tick.
    cspr_rt::session::prepare(&loaded, &cspr_rt::supervisor::StopOptions::none()).unwrap()
}

fn tick(c: &mut Criterion) {
    let mut g = c.benchmark_group("tick");
    for (name, example) in [
        ("3dof", "3dof-circle-winches.json"),
        ("6dof", "6dof-constant-orientation-ellipse.json"),
    ] {
        let p = program(example);
        let n = p.n_cables();
        let duration = p.main.duration_s();
        let dt = 1e-3;
        let mut sp = Setpoint::zero(n);
        let mut out = [0u8; MAX_FRAME];
        let mut t = 0.0;
        g.bench_function(name, |b| {
            b.iter(|| {
                t = if t + dt > duration { 0.0 } else { t + dt };
                sp.seq = sp.seq.wrapping_add(1);
                let (_, kin) = runner::command(&p, &*p.main, black_box(t), &mut sp);
                black_box(kin.length_m[0]);
                black_box(frame::encode(&Message::Setpoint(sp), &mut out))
            })
        });
    }
    g.finish();
}

criterion_group!(benches, tick);
criterion_main!(benches);
