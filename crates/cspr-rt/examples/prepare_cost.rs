//! `cspr run`'s preparation alone (re-verification, lead-in, lead-out,
//! stop table), for callgrind A/B comparisons of its instruction count
//! (`benches/prepare.rs` is the timed one):
//!
//! ```text
//! cspr plan examples/planar-horizontal-rotation.json -o /tmp/phr -q
//! cargo build --release -p cspr-rt --example prepare_cost
//! valgrind --tool=callgrind target/release/examples/prepare_cost /tmp/phr/plan.json
//! ```
//!
//! Prints, per plan, the wall-clock time of one preparation (noisy on a
//! shared machine: compare instruction counts), the stop count and the
//! longest stop wait.

use cspr_rt::session;
use cspr_rt::supervisor::StopOptions;
use std::path::Path;

fn main() {
    let plans: Vec<String> = std::env::args().skip(1).collect();
    if plans.is_empty() {
        eprintln!("usage: prepare_cost PLAN.json...");
        std::process::exit(1);
    }
    for plan in &plans {
        let loaded = match session::load(Path::new(plan), None) {
            Ok(l) => l,
            Err(e) => {
                eprintln!("{plan}: {e}");
                std::process::exit(1);
            }
        };
        let started = std::time::Instant::now();
        match session::prepare(&loaded, &StopOptions::default()) {
            Ok(p) => println!(
                "{plan}: prepared in {:.3} s, {} stops, longest stop wait {:.3} s",
                started.elapsed().as_secs_f64(),
                p.stops.len(),
                p.longest_stop_wait().wait_s
            ),
            Err(e) => println!("{plan}: refused: {e}"),
        }
    }
}
