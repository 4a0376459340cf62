//! The slow static move to the plan's start pose (`cspr run
//! --move-to-start`): where the drives report the robot off the start, its
//! pose is found from the reported cable lengths
//! ([`cspr_core::forward_kinematics`]) and a rest-to-rest move along the
//! straight line to the start is prepended to the program.
//!
//! The move is a Ch. 7 transition between two rests,
//! `p(t) = p_0 + U(t/T) (p_start − p_0)` (Eq. 7.8 with a rest source and a
//! rest goal; the orientation by the modified SLERP of [`cspr_core::blend`]),
//! slow enough that the tensions stay near the static ones: every point of
//! the platform moves at most `max_speed_mps` and accelerates at most
//! [`MAX_ACCEL_G`] of gravity. A "static" move needs every pose of the
//! path inside the static workspace (checked), and it is verified like the
//! plan (inverse dynamics, winch limits); the stop table covers it too.

use crate::program::{Program, Stop};
use crate::supervisor::{
    PrepareOptions, Refusal, StopSearch, check_stop_wait, verify_with_winches,
};
use cspr_core::Pose;
use cspr_core::blend::Blend;
use cspr_core::dynamics::is_statically_feasible;
use cspr_core::forward_kinematics::{forward_kinematics, length_residual_m};
use cspr_core::quat;
use cspr_core::robot::MAX_CABLES;
use cspr_core::trajectory::{Piece, Piecewise, Rest, Trajectory, Transition};
use std::sync::Arc;

/// Peak acceleration of the move, as a fraction of gravity: the dynamic
/// tensions stay within about this fraction of the static ones.
pub const MAX_ACCEL_G: f64 = 0.02;
/// Shortest move [s].
const MIN_DURATION_S: f64 = 0.5;
/// Longest move searched when the winch limits need a slower one [s].
const MAX_DURATION_S: f64 = 600.0;

/// Settings of the move.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MoveOptions {
    /// Fastest any platform point moves [m/s].
    pub max_speed_mps: f64,
}

impl Default for MoveOptions {
    fn default() -> Self {
        MoveOptions {
            max_speed_mps: 0.05,
        }
    }
}

/// What the move does.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StartMove {
    /// The pose found from the drives' positions.
    pub from: Pose,
    pub to: Pose,
    pub distance_m: f64,
    pub angle_rad: f64,
    pub duration_s: f64,
    /// Stops added for the move.
    pub stops: usize,
}

/// The program with a verified move from where the drives report the
/// robot (`reported` counts) to its start prepended.
pub fn prepend_move(
    program: &Program,
    reported: &[i32; MAX_CABLES],
    move_opts: &MoveOptions,
    opts: &PrepareOptions,
) -> Result<(Program, StartMove), Refusal> {
    let robot = &program.robot;
    let n = program.n_cables();
    let lengths: Vec<f64> = (0..n)
        .map(|j| program.winches[j].length_m(reported[j]))
        .collect();
    let to = program.main.motion(0.0).pose;
    let fk_refusal = |detail: String| Refusal::ForwardKinematics {
        lengths_m: lengths.clone(),
        detail,
    };
    let from = forward_kinematics(robot, &lengths, &to).map_err(|e| fk_refusal(e.to_string()))?;
    // The reported lengths are quantised; FK inverts them exactly.
    let residual = length_residual_m(robot, &lengths, &from);
    let quantum = program
        .winches
        .iter()
        .map(|w| w.quantisation_m())
        .fold(0.0, f64::max);
    if residual > quantum + 1e-9 {
        return Err(fk_refusal(format!(
            "no pose has these lengths (largest residual {:.4} mm)",
            residual * 1e3
        )));
    }
    let min_tension_n = opts.verify.min_tension_n;
    let (p0, p1) = (from.position_m, to.position_m);
    if !is_statically_feasible(robot, &from, min_tension_n) {
        return Err(Refusal::StartNotStatic {
            position_m: [p0.x, p0.y, p0.z],
            min_tension_n,
        });
    }

    // Duration: the farthest platform point travels `reach`.
    let distance_m = (p1 - p0).norm();
    // The same rotation on the short way round from the current orientation.
    let to = Pose {
        orientation: quat::shortest_arc(&from.orientation, &to.orientation),
        ..to
    };
    let angle_rad = from.orientation.angle_to(&to.orientation);
    let radius_m = robot
        .cables
        .iter()
        .map(|c| c.attach_m.norm())
        .fold(0.0, f64::max);
    let reach = distance_m + angle_rad * radius_m;
    let (peak_du, peak_ddu) = peak_rates(opts.blend);
    let max_accel = MAX_ACCEL_G * robot.gravity_mps2.norm();
    let mut duration_s = (peak_du * reach / move_opts.max_speed_mps)
        .max((peak_ddu * reach / max_accel).sqrt())
        .max(MIN_DURATION_S);

    // Every pose of the straight path inside the static workspace.
    let source: Arc<dyn Trajectory> = Arc::new(Rest {
        pose: from,
        duration_s: 0.0,
    });
    let goal: Arc<dyn Trajectory> = Arc::new(Rest {
        pose: to,
        duration_s: 0.0,
    });
    let mut tr = Transition {
        source,
        goal,
        depart_s: 0.0,
        goal_start_s: 0.0,
        duration_s,
        blend: opts.blend,
    };
    let samples = ((reach / 1e-3).ceil() as usize).clamp(50, 5000);
    for i in 0..=samples {
        let pose = tr.motion(duration_s * i as f64 / samples as f64).pose;
        if !is_statically_feasible(robot, &pose, min_tension_n) {
            let p = pose.position_m;
            return Err(Refusal::MoveLeavesStatic {
                from_m: [p0.x, p0.y, p0.z],
                to_m: [p1.x, p1.y, p1.z],
                at_m: [p.x, p.y, p.z],
                min_tension_n,
            });
        }
    }

    // Verified like the plan; slower while a winch limit is exceeded.
    let what = "move to the start pose";
    loop {
        match verify_with_winches(robot, &program.winches, &tr, &opts.verify, what) {
            Ok(_) => break,
            Err(Refusal::WinchLimit { .. }) if duration_s * 1.25 <= MAX_DURATION_S => {
                duration_s *= 1.25;
                tr = tr.with_duration(duration_s);
            }
            Err(e) => return Err(e),
        }
    }

    let moving: Arc<dyn Trajectory> = Arc::new(tr);
    let main = Piecewise::new(vec![
        Piece {
            kind: "move to start".into(),
            trajectory: moving.clone(),
            local_start_s: 0.0,
            duration_s,
        },
        Piece {
            kind: "plan as run".into(),
            trajectory: program.main.clone(),
            local_start_s: 0.0,
            duration_s: program.main.duration_s(),
        },
    ])
    .expect("two pieces");
    // Stops during the move: back to rest where the request departs (on the
    // path, so statically feasible), or at either end of the move.
    let search = StopSearch {
        robot,
        winches: &program.winches,
        source: &moving,
        candidates: &[from, to],
        here_too: true,
        join: None,
        lead_in_end_s: 0.0,
        opts,
    };
    let (mut stops, detail) = search.grid(0.0, duration_s, None);
    let added = stops.len();
    stops.extend(program.stops.iter().map(|s| Stop {
        depart_s: s.depart_s + duration_s,
        ..s.clone()
    }));
    let out = Program {
        robot: robot.clone(),
        winches: program.winches.clone(),
        main: Arc::new(main),
        stops,
        stops_end_s: program.stops_end_s + duration_s,
        rest: program.rest,
        plan_start_s: program.plan_start_s + duration_s,
        plan_end_s: program.plan_end_s + duration_s,
    };
    check_stop_wait(&out, opts, "move to the start pose and plan", &detail)?;
    Ok((
        out,
        StartMove {
            from,
            to,
            distance_m,
            angle_rad,
            duration_s,
            stops: added,
        },
    ))
}

/// Peak `dU/dτ` and `d²U/dτ²` of a blend (sampled; 15/8 and 10/√3 for the quintic).
fn peak_rates(blend: Blend) -> (f64, f64) {
    let samples = 1000;
    (0..=samples).fold((0.0, 0.0), |(a, b), i| {
        let v = blend.eval(i as f64 / samples as f64, 1.0);
        (f64::max(a, v.du.abs()), f64::max(b, v.ddu.abs()))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quintic_peaks_are_the_closed_form_ones() {
        let (du, ddu) = peak_rates(Blend::Quintic);
        assert!((du - 15.0 / 8.0).abs() < 1e-9);
        assert!((ddu - 10.0 / 3f64.sqrt()).abs() < 1e-4);
    }
}
