//! The inverse kinematics (Eqs. 2.5, 4.1) and inverse dynamics (Eqs.
//! 4.4–4.8) of the fully actuated robots without pulleys — as many cables
//! as degrees of freedom: the thesis' 3-cable point mass, the 3-cable
//! planar and the 6-cable rigid platform — for a block of samples at once.
//!
//! The samples are processed [`LANES`] at a time, structure of arrays:
//! every quantity of the scalar path ([`crate::kinematics`],
//! [`crate::dynamics::tensions`]) is an array over the lanes, and the
//! elimination with partial pivoting swaps rows by selects instead of
//! branches, so the compiler runs one instruction for several samples
//! (SSE2: two lanes per instruction). Each lane sees **the same operations
//! in the same order** as the scalar path (IEEE `+ − × ÷ √` are exact and
//! Rust never contracts to FMA by itself), so every sample's result is the
//! scalar result bit for bit; the tests assert that, and verification's
//! output does not depend on which path ran.
//!
//! Verification's samples come with their tension rates and the static
//! check ([`inverse_dynamics_rates_block`], [`tensions_with_rate`]'s
//! bits): the elimination takes the at-rest wrench as a second right-hand
//! side and keeps its factors (each pivot step's swap masks and
//! multipliers, `U`), which then solve the rates' right-hand side.
//!
//! The elimination goes a column at a time with the matrix stored by
//! column, each column copied into registers, swapped and reduced there,
//! and stored whole: written row by row on the stack, LLVM turns each
//! conditional swap into masked stores (`vmaskmovpd`), microcoded on AMD
//! cores and fatal to store forwarding; that alone was about a quarter of
//! the 6-DOF sample's time.
//!
//! What differs from the scalar path is only where the arithmetic of a
//! sample is not the same for every lane: the attachment offsets `Q a_j`,
//! the rotating terms of `ρ̇_j`, `ρ̈_j` and the required wrench are
//! computed per lane by the scalar code itself (for the point mass and
//! translations at constant orientation, the periodic family, that is a
//! handful of subtractions), the rest runs across the lanes.

#[cfg(doc)]
use crate::dynamics::tensions_with_rate;
use crate::dynamics::{SINGULAR_PIVOT_RATIO, Singular, Tensions, checked, required_wrench};
use crate::kinematics::CableKinematics;
use crate::motion::Motion;
use crate::robot::{MAX_CABLES, PlatformKind, Robot};
use nalgebra::{Matrix3, UnitQuaternion, Vector3};

/// Samples computed per instruction stream (two SSE2 registers, one AVX).
pub const LANES: usize = 4;
/// Samples of one [`SampleBlock`].
pub const BLOCK: usize = 64;
/// The most cables a square robot has (the 6-DOF platform).
const MAX_SQUARE: usize = 6;

// Chunks of lanes tile a block (a short last chunk computes lanes past
// its samples, which land in the block's unused slots).
const _: () = assert!(BLOCK / LANES * LANES == BLOCK);

/// One quantity across the lanes.
type V = [f64; LANES];

/// Whether `robot` is one this module computes: square (`n = m`), no
/// pulleys. The others stay on the scalar path.
pub fn applies(robot: &Robot) -> bool {
    robot.cables.len() == robot.kind.dof() && robot.cables.iter().all(|c| c.pulley.is_none())
}

/// The kinematics and tensions of up to [`BLOCK`] samples, structure of
/// arrays (indexed `[cable][sample]`).
#[derive(Debug, Clone)]
pub struct SampleBlock {
    /// Samples filled by the last [`inverse_dynamics_block`].
    pub len: usize,
    n: usize,
    /// A point mass: every `Q a_j` is zero (not stored).
    point: bool,
    length_m: [[f64; BLOCK]; MAX_SQUARE],
    unit: [[[f64; BLOCK]; 3]; MAX_SQUARE],
    attach_world_m: [[[f64; BLOCK]; 3]; MAX_SQUARE],
    rate_mps: [[f64; BLOCK]; MAX_SQUARE],
    accel_mps2: [[f64; BLOCK]; MAX_SQUARE],
    tension_n: [[f64; BLOCK]; MAX_SQUARE],
    pivot_ratio: [f64; BLOCK],
    /// The verdict of [`SampleBlock::solved`], computed across the lanes.
    solved: [bool; BLOCK],
    /// [`inverse_dynamics_rates_block`]'s tension rates [N/s] and static
    /// verdicts (unset by [`inverse_dynamics_block`]).
    tension_rate_nps: [[f64; BLOCK]; MAX_SQUARE],
    held: [bool; BLOCK],
}

impl Default for SampleBlock {
    fn default() -> Self {
        SampleBlock::new()
    }
}

impl SampleBlock {
    /// An empty block (about 30 kB: keep one per sample stream).
    pub fn new() -> SampleBlock {
        SampleBlock {
            len: 0,
            n: 0,
            point: false,
            length_m: [[0.0; BLOCK]; MAX_SQUARE],
            unit: [[[0.0; BLOCK]; 3]; MAX_SQUARE],
            attach_world_m: [[[0.0; BLOCK]; 3]; MAX_SQUARE],
            rate_mps: [[0.0; BLOCK]; MAX_SQUARE],
            accel_mps2: [[0.0; BLOCK]; MAX_SQUARE],
            tension_n: [[0.0; BLOCK]; MAX_SQUARE],
            pivot_ratio: [0.0; BLOCK],
            solved: [false; BLOCK],
            tension_rate_nps: [[0.0; BLOCK]; MAX_SQUARE],
            held: [false; BLOCK],
        }
    }

    /// Cable `j`'s tension at sample `i` [N] (NaN where singular).
    #[inline]
    pub fn tension_n(&self, i: usize, j: usize) -> f64 {
        self.tension_n[j][i]
    }

    /// Whether sample `i` is solved: [`SampleBlock::tensions`] is `Ok`
    /// (the pivot ratio at least [`SINGULAR_PIVOT_RATIO`], every tension
    /// finite), without building the value.
    #[inline]
    pub fn solved(&self, i: usize) -> bool {
        self.solved[i]
    }

    /// After [`inverse_dynamics_rates_block`]: sample `i`'s tension rates
    /// as [`tensions_with_rate`] gives them (`None` where the tensions
    /// are not solved).
    #[inline]
    pub fn tension_rate(&self, i: usize) -> Option<[f64; MAX_CABLES]> {
        self.solved[i].then(|| {
            let mut df = [0.0; MAX_CABLES];
            for (j, df) in df[..self.n].iter_mut().enumerate() {
                *df = self.tension_rate_nps[j][i];
            }
            df
        })
    }

    /// After [`inverse_dynamics_rates_block`]: sample `i`'s static verdict
    /// as [`tensions_with_rate`] gives it (`true` without a lower limit).
    #[inline]
    pub fn held(&self, i: usize) -> bool {
        self.held[i]
    }

    /// The tensions of sample `i` as [`crate::dynamics::tensions`] returns
    /// them for `motion` (the sample's motion, named in the error).
    #[inline]
    pub fn tensions(&self, i: usize, motion: &Motion) -> Result<Tensions, Singular> {
        let mut t = Tensions {
            n: self.n,
            tension_n: [0.0; MAX_CABLES],
            pivot_ratio: self.pivot_ratio[i],
        };
        for j in 0..self.n {
            t.tension_n[j] = self.tension_n[j][i];
        }
        checked(t, motion)
    }

    /// Sample `i`'s kinematics written into `kin` as
    /// [`crate::kinematics::cable_kinematics_into`] writes them.
    #[inline]
    pub fn kinematics_into(&self, i: usize, kin: &mut CableKinematics) {
        kin.n = self.n;
        for j in 0..self.n {
            let v = |x: &[[f64; BLOCK]; 3]| Vector3::new(x[0][i], x[1][i], x[2][i]);
            kin.attach_world_m[j] = if self.point {
                Vector3::zeros()
            } else {
                v(&self.attach_world_m[j])
            };
            kin.length_m[j] = self.length_m[j][i];
            kin.free_length_m[j] = self.length_m[j][i];
            kin.unit[j] = v(&self.unit[j]);
            kin.rate_mps[j] = self.rate_mps[j][i];
            kin.accel_mps2[j] = self.accel_mps2[j][i];
        }
    }
}

/// The inverse kinematics and tensions of `motions` (at most [`BLOCK`];
/// `robot` one that [`applies`]) into `out`: sample `i` is
/// [`crate::dynamics::inverse_dynamics_into`] of `motions[i]`, bit for bit.
///
/// # Panics
/// If `robot` is not one that [`applies`] or `motions` is longer than a
/// block (programming errors: callers check [`applies`] once per robot).
pub fn inverse_dynamics_block(robot: &Robot, motions: &[Motion], out: &mut SampleBlock) {
    assert!(applies(robot) && motions.len() <= BLOCK);
    out.len = motions.len();
    out.n = robot.cables.len();
    out.point = robot.kind == PlatformKind::PointMass;
    dispatch::block(robot, motions, None, out);
}

/// What verification asks of each sample besides its tensions
/// ([`tensions_with_rate`]'s inputs): the motion `later[i]` at
/// `t_i + dt_s[i]` for the tension rate, and the lower limit of the static
/// check, if any.
#[derive(Debug, Clone, Copy)]
pub struct RateRequest<'a> {
    /// The motions the wrench's forward difference goes to.
    pub later: &'a [Motion],
    /// Their time steps [s] (nonzero).
    pub dt_s: &'a [f64],
    /// The static check's lower tension limit [N] (`None`: no check).
    pub static_lower: Option<f64>,
}

/// [`inverse_dynamics_block`] with, for each sample, what
/// [`tensions_with_rate`] returns besides the tensions: the tension rates
/// ([`SampleBlock::tension_rate`]) and the static verdict
/// ([`SampleBlock::held`]), bit for bit.
///
/// # Panics
/// As [`inverse_dynamics_block`], or if `rates` does not give one later
/// motion and step per motion.
pub fn inverse_dynamics_rates_block(
    robot: &Robot,
    motions: &[Motion],
    rates: &RateRequest,
    out: &mut SampleBlock,
) {
    assert!(applies(robot) && motions.len() <= BLOCK);
    assert!(rates.later.len() == motions.len() && rates.dt_s.len() == motions.len());
    out.len = motions.len();
    out.n = robot.cables.len();
    out.point = robot.kind == PlatformKind::PointMass;
    dispatch::block(robot, motions, Some(rates), out);
}

/// The kernel for `robot`'s kind, compiled for the instruction set of its
/// caller ([`dispatch`]); with the rates if `RATED` (and `rates` given).
#[inline(always)]
fn block_for_kind<const RATED: bool>(
    robot: &Robot,
    motions: &[Motion],
    rates: Option<&RateRequest>,
    out: &mut SampleBlock,
) {
    match robot.kind {
        PlatformKind::PointMass => run::<3, RATED>(robot, motions, rates, out, [0, 1, 2]),
        PlatformKind::Planar => run::<3, RATED>(robot, motions, rates, out, [0, 1, 5]),
        PlatformKind::Rigid => run::<6, RATED>(robot, motions, rates, out, [0, 1, 2, 3, 4, 5]),
    }
}

/// Runtime dispatch: the release build targets plain x86-64 (SSE2, two
/// lanes per instruction and selects of three instructions each), and the
/// product runs on controllers without AVX2, so no global `target-cpu`;
/// where the CPU has AVX2 the same kernel compiled for it runs four lanes
/// per instruction with one-instruction selects (`vblendvpd`). FMA is not
/// enabled (and Rust never contracts `a * b + c` by itself), so both
/// compilations perform the same IEEE operations: the results are the same
/// bit for bit (the tests run both against the scalar path).
#[allow(unsafe_code)]
mod dispatch {
    use super::{Motion, RateRequest, Robot, SampleBlock, block_for_kind};

    #[inline]
    pub(super) fn block(
        robot: &Robot,
        motions: &[Motion],
        rates: Option<&RateRequest>,
        out: &mut SampleBlock,
    ) {
        // The kernels with and without the rates are separate functions
        // (each compiles as if the other did not exist).
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2 (checked just above), the only
            // requirement for calling a `#[target_feature(enable = "avx2")]`
            // function; the function itself is safe code.
            return unsafe {
                match rates {
                    None => block_avx2::<false>(robot, motions, rates, out),
                    Some(_) => block_avx2::<true>(robot, motions, rates, out),
                }
            };
        }
        match rates {
            None => portable::<false>(robot, motions, rates, out),
            Some(_) => portable::<true>(robot, motions, rates, out),
        }
    }

    /// [`block_for_kind`] for the instruction set of the build.
    #[inline(never)]
    fn portable<const RATED: bool>(
        robot: &Robot,
        motions: &[Motion],
        rates: Option<&RateRequest>,
        out: &mut SampleBlock,
    ) {
        block_for_kind::<RATED>(robot, motions, rates, out)
    }

    /// [`block_for_kind`] compiled with AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[inline(never)]
    unsafe fn block_avx2<const RATED: bool>(
        robot: &Robot,
        motions: &[Motion],
        rates: Option<&RateRequest>,
        out: &mut SampleBlock,
    ) {
        block_for_kind::<RATED>(robot, motions, rates, out)
    }
}

/// The per-lane inputs of one chunk: the motion's position, velocity and
/// acceleration, each cable's attachment offset `Q a_j` (zero for the point
/// mass), the moment rows of the required wrench, and where a lane rotates,
/// each cable's `ρ̇_j`, `ρ̈_j` (`SPIN`; otherwise they are `ṗ`, `p̈`).
struct Inputs<const N: usize> {
    p: [V; 3],
    v: [V; 3],
    acc: [V; 3],
    qa: [[V; 3]; N],
    moment: [V; 3],
    rho_dot: [[V; 3]; N],
    rho_ddot: [[V; 3]; N],
}

/// An orientation, its rotation matrix and the attachment offsets `Q a_j`.
type Seen<const N: usize> = Option<(UnitQuaternion<f64>, Matrix3<f64>, [Vector3<f64>; N])>;

/// Which of the scalar path's branches a chunk's lanes take.
#[derive(Clone, Copy, PartialEq)]
enum Branch {
    /// No attachment offsets, no rotation: `ρ = p − b`.
    Point,
    /// `ρ = p + Qa − b` with `ρ̇ = ṗ`, `ρ̈ = p̈` (every lane at `ω = ω̇ = 0`).
    Still,
    /// Some lane rotates: per-cable `ρ̇`, `ρ̈`.
    Spin,
}

/// The per-lane inputs of the tension rates ([`tensions_with_rate`]):
/// the later motion's acceleration and moment rows (its wrench), `1/dt`,
/// and the angular velocity in the world frame `ω_w = q ω` (zero for the
/// point mass and where `ω = 0`, as there).
struct RateInputs {
    acc_later: [V; 3],
    moment_later: [V; 3],
    inv_dt: V,
    w_world: [V; 3],
}

impl RateInputs {
    /// Lanes `ms` (at `first` of the request) by the scalar path's own
    /// expressions; whole zero vectors where no lane rotates.
    #[inline(always)]
    fn of(robot: &Robot, rates: &RateRequest, first: usize, ms: &[&Motion; LANES]) -> RateInputs {
        let last = rates.later.len() - 1;
        let later: [&Motion; LANES] = std::array::from_fn(|l| &rates.later[(first + l).min(last)]);
        let zero = [[0.0; LANES]; 3];
        let mut inp = RateInputs {
            acc_later: std::array::from_fn(|k| map(|l| later[l].acceleration_mps2[k])),
            moment_later: zero,
            inv_dt: map(|l| 1.0 / rates.dt_s[(first + l).min(last)]),
            w_world: zero,
        };
        if robot.kind == PlatformKind::PointMass {
            return inp;
        }
        let still = |m: &Motion| {
            m.angular_velocity_rps == Vector3::zeros()
                && m.angular_acceleration_rps2 == Vector3::zeros()
        };
        if !later.iter().all(|m| still(m)) {
            for (l, m) in later.iter().enumerate() {
                let w = required_wrench(robot, m);
                for k in 0..3 {
                    inp.moment_later[k][l] = w[3 + k];
                }
            }
        }
        if !ms
            .iter()
            .all(|m| m.angular_velocity_rps == Vector3::zeros())
        {
            for (l, m) in ms.iter().enumerate() {
                if m.angular_velocity_rps != Vector3::zeros() {
                    let w = m.pose.orientation * m.angular_velocity_rps;
                    for k in 0..3 {
                        inp.w_world[k][l] = w[k];
                    }
                }
            }
        }
        inp
    }
}

#[inline(always)]
fn run<const N: usize, const RATED: bool>(
    robot: &Robot,
    motions: &[Motion],
    rates: Option<&RateRequest>,
    out: &mut SampleBlock,
    rows: [usize; N],
) {
    let z3 = [[0.0; LANES]; 3];
    let mut inp = Inputs::<N> {
        p: z3,
        v: z3,
        acc: z3,
        qa: [z3; N],
        moment: z3,
        rho_dot: [z3; N],
        rho_ddot: [z3; N],
    };
    let point = robot.kind == PlatformKind::PointMass;
    // The orientation of the last lane prepared and its `Q a_j` (the same
    // for a whole block at constant orientation), and whether every lane of
    // `inp.qa` holds those offsets.
    let mut seen: Seen<N> = None;
    let mut qa_is_seen = false;
    // The structure matrix of a chunk ([`lanes`] writes all of it).
    let mut a = [[[0.0; LANES]; N]; N];
    for (c, chunk) in motions.chunks(LANES).enumerate() {
        // A short last chunk repeats its last motion (its lanes land in
        // the block's unused samples).
        let ms: [&Motion; LANES] = std::array::from_fn(|l| &chunk[l.min(chunk.len() - 1)]);
        // Whole lanes at once: each quantity is built in a register and
        // stored as one vector, so the kernel's loads of it are forwarded.
        for k in 0..3 {
            inp.p[k] = map(|l| ms[l].pose.position_m[k]);
            inp.v[k] = map(|l| ms[l].velocity_mps[k]);
            inp.acc[k] = map(|l| ms[l].acceleration_mps2[k]);
        }
        let mut spins = [false; LANES];
        if !point {
            if still_at_seen(&ms, &seen) {
                // The common case of the periodic family: no lane rotates
                // and all are at the orientation already prepared, so the
                // offsets are those of the last chunk and the moment rows
                // are zero, as `required_wrench` has them at ω = ω̇ = 0.
                if !qa_is_seen {
                    let (_, _, qa) = seen.as_ref().expect("still_at_seen needs it");
                    for j in 0..N {
                        for k in 0..3 {
                            inp.qa[j][k] = [qa[j][k]; LANES];
                        }
                    }
                    qa_is_seen = true;
                }
                inp.moment = [[0.0; LANES]; 3];
            } else {
                for (l, m) in ms.iter().enumerate() {
                    spins[l] = prepare_rotation(robot, m, l, &mut inp, &mut seen);
                }
                qa_is_seen = false;
            }
        }
        let spin = spins.contains(&true);
        if spin {
            fill_still_rates(&mut inp, &spins);
        }
        let branch = match (point, spin) {
            (true, _) => Branch::Point,
            (false, false) => Branch::Still,
            (false, true) => Branch::Spin,
        };
        let base = c * LANES;
        let rated = match rates {
            Some(r) if RATED => Some((RateInputs::of(robot, r, base, &ms), r.static_lower)),
            _ => None,
        };
        let rated = rated.as_ref().map(|(inp, lower)| (inp, *lower));
        // One body for the three cases, so each compiles without the others' work.
        match branch {
            Branch::Point => lanes::<N, 0, RATED>(robot, &inp, rated, &rows, &mut a, out, base),
            Branch::Still => lanes::<N, 1, RATED>(robot, &inp, rated, &rows, &mut a, out, base),
            Branch::Spin => lanes::<N, 2, RATED>(robot, &inp, rated, &rows, &mut a, out, base),
        }
    }
}

/// The rotating platform's per-lane inputs of lane `l` from motion `m`, by
/// the scalar path's own expressions ([`crate::kinematics`]' `fill`,
/// [`required_wrench`]); whether the lane rotates.
#[inline(always)]
fn prepare_rotation<const N: usize>(
    robot: &Robot,
    m: &Motion,
    l: usize,
    inp: &mut Inputs<N>,
    seen: &mut Seen<N>,
) -> bool {
    let o = m.pose.orientation;
    let (q, qa) = match seen {
        Some((s, q, qa)) if same_bits(s, &o) => (*q, *qa),
        _ => {
            let q = o.to_rotation_matrix();
            let qa: [Vector3<f64>; N] = std::array::from_fn(|j| q * robot.cables[j].attach_m);
            *seen = Some((o, *q.matrix(), qa));
            (*q.matrix(), qa)
        }
    };
    for j in 0..N {
        for k in 0..3 {
            inp.qa[j][k][l] = qa[j][k];
        }
    }
    let still = m.angular_velocity_rps == Vector3::zeros()
        && m.angular_acceleration_rps2 == Vector3::zeros();
    let w = required_wrench(robot, m);
    for k in 0..3 {
        inp.moment[k][l] = w[3 + k];
    }
    if still {
        // Its per-cable ρ̇ = ṗ, ρ̈ = p̈ are filled in only if another lane
        // of the chunk rotates ([`fill_still_rates`]).
        return false;
    }
    let w = q * m.angular_velocity_rps;
    let alpha = q * m.angular_acceleration_rps2;
    for j in 0..N {
        let wqa = w.cross(&qa[j]);
        let rho_dot = m.velocity_mps + wqa;
        let rho_ddot = m.acceleration_mps2 + alpha.cross(&qa[j]) + w.cross(&wqa);
        for k in 0..3 {
            inp.rho_dot[j][k][l] = rho_dot[k];
            inp.rho_ddot[j][k][l] = rho_ddot[k];
        }
    }
    true
}

/// The per-cable `ρ̇_j = ṗ`, `ρ̈_j = p̈` of the lanes that do not rotate,
/// in a chunk where some lane does (`spins`).
#[inline(always)]
fn fill_still_rates<const N: usize>(inp: &mut Inputs<N>, spins: &[bool; LANES]) {
    for l in (0..LANES).filter(|&l| !spins[l]) {
        for j in 0..N {
            for k in 0..3 {
                inp.rho_dot[j][k][l] = inp.v[k][l];
                inp.rho_ddot[j][k][l] = inp.acc[k][l];
            }
        }
    }
}

/// Whether no motion of `ms` rotates (`ω = ω̇ = 0`) and each is at the
/// orientation of `seen`, bit for bit.
#[inline(always)]
fn still_at_seen<const N: usize>(ms: &[&Motion; LANES], seen: &Seen<N>) -> bool {
    let Some((o, _, _)) = seen else {
        return false;
    };
    ms.iter().all(|m| {
        m.angular_velocity_rps == Vector3::zeros()
            && m.angular_acceleration_rps2 == Vector3::zeros()
            && same_bits(o, &m.pose.orientation)
    })
}

/// Whether two orientations have the same coordinates bit for bit (so
/// their rotation matrices are the same).
#[inline(always)]
fn same_bits(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>) -> bool {
    a.coords
        .iter()
        .zip(b.coords.iter())
        .all(|(x, y)| x.to_bits() == y.to_bits())
}

#[inline(always)]
fn map<T>(f: impl Fn(usize) -> T) -> [T; LANES] {
    std::array::from_fn(f)
}

/// `(a b + c d) + e f` lane by lane: a dot product of three (nalgebra's order).
#[inline(always)]
fn dot3(a: &[V; 3], b: &[V; 3]) -> V {
    map(|l| a[0][l] * b[0][l] + a[1][l] * b[1][l] + a[2][l] * b[2][l])
}

/// The kinematics and the elimination of one chunk across the lanes,
/// stored at samples `base..base + LANES` (`BRANCH`: 0 [`Branch::Point`],
/// 1 [`Branch::Still`], 2 [`Branch::Spin`]).
#[inline(always)]
fn lanes<const N: usize, const BRANCH: u8, const RATED: bool>(
    robot: &Robot,
    inp: &Inputs<N>,
    rated: Option<(&RateInputs, Option<f64>)>,
    rows: &[usize; N],
    a: &mut [[V; N]; N],
    out: &mut SampleBlock,
    base: usize,
) {
    let (point, spin) = (BRANCH == 0, BRANCH == 2);
    // |ṗ|² of every cable without rotation.
    let v2 = dot3(&inp.v, &inp.v);
    // The structure matrix' columns [e_j; e_j × Qa_j] (balanced rows),
    // stored by column: `a[j][i]` is row i of column j (every entry
    // written: the caller's scratch, so it is not zeroed chunk by chunk).
    for j in 0..N {
        let b = robot.cables[j].base_m;
        let qa = &inp.qa[j];
        let rho: [V; 3] = std::array::from_fn(|k| {
            if point {
                map(|l| inp.p[k][l] - b[k])
            } else {
                map(|l| inp.p[k][l] + qa[k][l] - b[k])
            }
        });
        let (rd, rdd) = if spin {
            (&inp.rho_dot[j], &inp.rho_ddot[j])
        } else {
            (&inp.v, &inp.acc)
        };
        // `set` of crate::kinematics: ρ = |ρ|, one division, e = ρ/ρ,
        // ρ̇ = e·ρ̇, ρ̈ = (|ρ̇|² − ρ̇²)/ρ + e·ρ̈.
        let len = map(|l| dot3(&rho, &rho)[l].sqrt());
        let inv = map(|l| 1.0 / len[l]);
        let e: [V; 3] = std::array::from_fn(|k| map(|l| rho[k][l] * inv[l]));
        let rate = dot3(&e, rd);
        let rd2 = if spin { dot3(rd, rd) } else { v2 };
        let edd = dot3(&e, rdd);
        let accel = map(|l| (rd2[l] - rate[l] * rate[l]) * inv[l] + edd[l]);
        for (i, &r) in rows.iter().enumerate() {
            a[j][i] = match r {
                0..=2 => e[r],
                // e × Qa (nalgebra's cross).
                3 => map(|l| e[1][l] * qa[2][l] - e[2][l] * qa[1][l]),
                4 => map(|l| e[2][l] * qa[0][l] - e[0][l] * qa[2][l]),
                _ => map(|l| e[0][l] * qa[1][l] - e[1][l] * qa[0][l]),
            };
        }
        let at = base..base + LANES;
        out.length_m[j][at.clone()].copy_from_slice(&len);
        out.rate_mps[j][at.clone()].copy_from_slice(&rate);
        out.accel_mps2[j][at.clone()].copy_from_slice(&accel);
        for k in 0..3 {
            out.unit[j][k][at.clone()].copy_from_slice(&e[k]);
            if !point {
                out.attach_world_m[j][k][at.clone()].copy_from_slice(&qa[k]);
            }
        }
    }
    // The balanced rows of [m(g − p̈); moment] (`required_wrench`).
    let (g, mass) = (robot.gravity_mps2, robot.mass_kg);
    let wrench: [V; N] = std::array::from_fn(|i| match rows[i] {
        r @ 0..=2 => map(|l| (g[r] - inp.acc[r][l]) * mass),
        r => inp.moment[r - 3],
    });
    let at = base..base + LANES;
    let Some((rate_inp, static_lower)) = rated.filter(|_| RATED) else {
        let ([x], ratio, _) = eliminate::<N, 1, false>(*a, [wrench]);
        out.pivot_ratio[at.clone()].copy_from_slice(&ratio);
        let solved = store_tensions(out, &x, &ratio, base);
        out.solved[at].copy_from_slice(&solved);
        return;
    };
    // With the rates (`tensions_with_rate`): the wrench at rest `[m g; 0]`
    // for the static check from the same elimination.
    let at_rest: [V; N] = std::array::from_fn(|i| match rows[i] {
        r @ 0..=2 => [(g[r] - 0.0) * mass; LANES],
        _ => [0.0; LANES],
    });
    let ([x, x_rest], ratio, lu) = eliminate::<N, 2, true>(*a, [wrench, at_rest]);
    let lu = lu.expect("asked for the factors");
    out.pivot_ratio[at.clone()].copy_from_slice(&ratio);
    let solved = store_tensions(out, &x, &ratio, base);
    out.solved[at.clone()].copy_from_slice(&solved);
    let held: [bool; LANES] = match static_lower {
        None => [true; LANES],
        Some(lower) => map(|l| {
            let mut min = f64::INFINITY;
            let mut finite = ratio[l] >= SINGULAR_PIVOT_RATIO;
            for x in &x_rest {
                finite &= x[l].is_finite();
                if x[l] < min {
                    min = x[l];
                }
            }
            finite && crate::robot::within_lower(min, lower)
        }),
    };
    out.held[at.clone()].copy_from_slice(&held);
    // ẇ − Ȧ f in the balanced rows: the wrench's forward difference, less
    // each column's rate (ė_j; ė_j × Qa_j + e_j × (ω_w × Qa_j)) times f_j.
    let full = |i: usize, acc: &[V; 3], moment: &[V; 3]| -> V {
        if i < 3 {
            map(|l| (g[i] - acc[i][l]) * mass)
        } else {
            moment[i - 3]
        }
    };
    let mut rhs: [V; N] = rows.map(|r| {
        let (w, w_later) = (
            full(r, &inp.acc, &inp.moment),
            full(r, &rate_inp.acc_later, &rate_inp.moment_later),
        );
        map(|l| (w_later[l] - w[l]) * rate_inp.inv_dt[l])
    });
    let cross = |a: &[V; 3], b: &[V; 3]| -> [V; 3] {
        [
            map(|l| a[1][l] * b[2][l] - a[2][l] * b[1][l]),
            map(|l| a[2][l] * b[0][l] - a[0][l] * b[2][l]),
            map(|l| a[0][l] * b[1][l] - a[1][l] * b[0][l]),
        ]
    };
    for j in 0..N {
        let e: [V; 3] = std::array::from_fn(|k| slot(&out.unit[j][k], base));
        let rate = slot(&out.rate_mps[j], base);
        let len = slot(&out.length_m[j], base);
        let inv = map(|l| 1.0 / len[l]);
        let col: [V; 6] = if point {
            // ρ̇_j = ṗ, and no moment rows.
            let e_dot: [V; 3] =
                std::array::from_fn(|k| map(|l| (inp.v[k][l] - e[k][l] * rate[l]) * inv[l]));
            let z = [0.0; LANES];
            [e_dot[0], e_dot[1], e_dot[2], z, z, z]
        } else {
            let qa = &inp.qa[j];
            let wqa = cross(&rate_inp.w_world, qa);
            let e_dot: [V; 3] = std::array::from_fn(|k| {
                map(|l| (inp.v[k][l] + wqa[k][l] - e[k][l] * rate[l]) * inv[l])
            });
            let (m1, m2) = (cross(&e_dot, qa), cross(&e, &wqa));
            let m_dot: [V; 3] = std::array::from_fn(|k| map(|l| m1[k][l] + m2[k][l]));
            [e_dot[0], e_dot[1], e_dot[2], m_dot[0], m_dot[1], m_dot[2]]
        };
        for (i, &r) in rows.iter().enumerate() {
            rhs[i] = map(|l| rhs[i][l] - x[j][l] * col[r][l]);
        }
    }
    let df = lu.solve(rhs);
    for j in 0..N {
        out.tension_rate_nps[j][at.clone()].copy_from_slice(&df[j]);
    }
}

/// `$body` for each index `$i < $n` (`$n` at most 8), the
/// loop written out: every index is a constant in its copy of the body, so
/// the elimination's rows and columns are fixed places, not a loop's.
macro_rules! each {
    ($i:ident < $n:expr, $body:block) => {
        each!(@ $i < $n, $body, 0 1 2 3 4 5 6 7)
    };
    (@ $i:ident < $n:expr, $body:block, $($k:literal)*) => {
        $(
            if $k < $n {
                let $i: usize = $k;
                $body
            }
        )*
    };
}

/// The tensions `x` stored at samples `base..`; the lanes' `solved`
/// verdicts (pivot ratio at least [`SINGULAR_PIVOT_RATIO`], all finite).
#[inline(always)]
fn store_tensions<const N: usize>(
    out: &mut SampleBlock,
    x: &[V; N],
    ratio: &V,
    base: usize,
) -> [bool; LANES] {
    let mut solved = map(|l| ratio[l] >= SINGULAR_PIVOT_RATIO);
    for j in 0..N {
        out.tension_n[j][base..base + LANES].copy_from_slice(&x[j]);
        solved = map(|l| solved[l] & x[j][l].is_finite());
    }
    solved
}

/// Lanes `base..base + LANES` of a stored quantity.
#[inline(always)]
fn slot(x: &[f64; BLOCK], base: usize) -> V {
    std::array::from_fn(|l| x[base + l])
}

/// Lanes `m` of `v[c]` and `v[r]` exchanged (one row swap of a column).
#[inline(always)]
fn swap_where<const N: usize>(m: &[bool; LANES], v: &mut [V; N], c: usize, r: usize) {
    let (top, low) = (v[c], v[r]);
    v[c] = map(|l| if m[l] { low[l] } else { top[l] });
    v[r] = map(|l| if m[l] { top[l] } else { low[l] });
}

/// `solve_factored` of [`crate::dynamics`] across the lanes, for the
/// matrix stored by column (`a[k][r]`: row r of column k) and `K`
/// right-hand sides: Gaussian elimination with partial pivoting by
/// compare-and-swap against each lower row (a select per lane; only the
/// columns from the pivot's on, as there), back substitution with
/// `1/U_ii`, the pivot ratio, the factors; a lane with a zero pivot gets
/// NaN and ratio 0, as the scalar path's early return.
///
/// Each element sees the scalar path's operations in its order, but the
/// work goes a column at a time: the pivot column's compare-and-swaps give
/// the swap of each lower row, then every later column (copied into
/// registers) takes those swaps and its reduction and is stored back whole.
/// (Row by row, with the matrix on the stack, the compiler turns each swap
/// into masked stores, which are slow and defeat store forwarding.)
#[inline(always)]
fn eliminate<const N: usize, const K: usize, const FACTORS: bool>(
    mut a: [[V; N]; N],
    mut b: [[V; N]; K],
) -> ([[V; N]; K], V, Option<Lu<N>>) {
    const { assert!(N <= MAX_SQUARE && N + K <= 8) };
    let mut pmin = [f64::INFINITY; LANES];
    let mut pmax = [0.0f64; LANES];
    let mut zero = [false; LANES];
    let mut inv_pivot = [[0.0; LANES]; N];
    let mut all_swaps = [[[false; LANES]; N]; N];
    let mut all_f = [[[0.0; LANES]; N]; N];
    each!(c < N, {
        let mut pivot_col = a[c];
        let mut swaps = [[false; LANES]; N];
        each!(r < N, {
            if r > c {
                swaps[r] = std::array::from_fn(|l| pivot_col[r][l].abs() > pivot_col[c][l].abs());
                swap_where(&swaps[r], &mut pivot_col, c, r);
            }
        });
        a[c] = pivot_col;
        let piv = pivot_col[c];
        for l in 0..LANES {
            pmin[l] = pmin[l].min(piv[l].abs());
            pmax[l] = pmax[l].max(piv[l].abs());
            zero[l] |= piv[l] == 0.0;
        }
        let inv = map(|l| 1.0 / piv[l]);
        inv_pivot[c] = inv;
        let f: [V; N] = std::array::from_fn(|r| map(|l| pivot_col[r][l] * inv[l]));
        // Columns c+1.. and the right-hand sides (from index N).
        each!(k < N + K, {
            if k > c {
                let mut col = if k < N { a[k] } else { b[k - N] };
                reduce(c, &swaps, &f, &mut col);
                if k < N {
                    a[k] = col;
                } else {
                    b[k - N] = col;
                }
            }
        });
        if FACTORS {
            all_swaps[c] = swaps;
            all_f[c] = f;
        }
    });
    let mut x = [[[0.0; LANES]; N]; K];
    each!(q < K, {
        x[q] = back_substitute(&a, &inv_pivot, &zero, &b[q]);
    });
    let ratio = map(|l| {
        if zero[l] {
            0.0
        } else if pmax[l] > 0.0 {
            pmin[l] / pmax[l]
        } else {
            0.0
        }
    });
    let lu = if FACTORS {
        Some(Lu {
            swaps: all_swaps,
            f: all_f,
            u: a,
            inv_pivot,
            zero,
        })
    } else {
        None
    };
    (x, ratio, lu)
}

/// The back substitution of a reduced right-hand side `b` with `U` (by
/// column) and `1/U_ii` (NaN in the lanes with a zero pivot).
#[inline(always)]
fn back_substitute<const N: usize>(
    u: &[[V; N]; N],
    inv_pivot: &[V; N],
    zero: &[bool; LANES],
    b: &[V; N],
) -> [V; N] {
    let mut x = [[0.0f64; LANES]; N];
    each!(i < N, {
        let c = N - 1 - i;
        let mut s = b[c];
        each!(k < N, {
            if k > c {
                s = map(|l| s[l] - u[k][c][l] * x[k][l]);
            }
        });
        x[c] = map(|l| {
            if zero[l] {
                f64::NAN
            } else {
                s[l] * inv_pivot[c][l]
            }
        });
    });
    x
}

/// Pivot step `c` (its row swaps `swaps[r]` and multipliers `f[r]`)
/// applied to a column or right-hand side held in registers: the swaps,
/// then the reduction of the rows below.
#[inline(always)]
fn reduce<const N: usize>(c: usize, swaps: &[[bool; LANES]; N], f: &[V; N], col: &mut [V; N]) {
    each!(r < N, {
        if r > c {
            swap_where(&swaps[r], col, c, r);
        }
    });
    each!(r < N, {
        if r > c {
            col[r] = map(|l| col[r][l] - f[r][l] * col[c][l]);
        }
    });
}

/// The factors of one [`eliminate`] (`P A = L U` across the lanes): each
/// pivot step's row swaps and multipliers, `U` by column, `1/U_ii`, and
/// the lanes with a zero pivot.
struct Lu<const N: usize> {
    /// `swaps[c][r]`: the lanes whose rows c and r step c exchanged.
    swaps: [[[bool; LANES]; N]; N],
    /// `f[c][r]`: step c's multiplier of row r (r > c).
    f: [[V; N]; N],
    u: [[V; N]; N],
    inv_pivot: [V; N],
    zero: [bool; LANES],
}

impl<const N: usize> Lu<N> {
    /// `x` with `A x = b` for a later right-hand side: the elimination's
    /// steps on `b`, then the back substitution (`Factors::solve` of the
    /// scalar path, the same operations in the same order).
    #[inline(always)]
    fn solve(&self, mut b: [V; N]) -> [V; N] {
        each!(c < N, {
            reduce(c, &self.swaps[c], &self.f[c], &mut b);
        });
        back_substitute(&self.u, &self.inv_pivot, &self.zero, &b)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::{inverse_dynamics_into, tensions_with_rate};
    use crate::motion::Pose;
    use crate::quat;
    use proptest::prelude::*;

    /// Bit-for-bit equality of two floats (NaN equal to NaN).
    fn same(a: f64, b: f64) -> bool {
        a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
    }

    /// Every sample of the block equals the scalar path bit for bit:
    /// kinematics, tensions, pivot ratio, the singular verdict. Returns
    /// how many samples are singular.
    fn assert_block_is_scalar(robot: &Robot, motions: &[Motion]) -> usize {
        let mut singular = 0;
        let mut block = SampleBlock::new();
        inverse_dynamics_block(robot, motions, &mut block);
        // The portable compilation (SSE2) gives the same bits as the
        // dispatched one (AVX2 where the CPU has it).
        let mut portable = block.clone();
        block_for_kind::<false>(robot, motions, None, &mut portable);
        assert_eq!(format!("{portable:?}"), format!("{block:?}"));
        let mut kin = CableKinematics::ZERO;
        let mut got = CableKinematics::ZERO;
        for (i, m) in motions.iter().enumerate() {
            let want = inverse_dynamics_into(robot, m, &mut kin);
            block.kinematics_into(i, &mut got);
            let fields = |k: &CableKinematics, j: usize| {
                [
                    k.length_m[j],
                    k.free_length_m[j],
                    k.rate_mps[j],
                    k.accel_mps2[j],
                    k.unit[j].x,
                    k.unit[j].y,
                    k.unit[j].z,
                    k.attach_world_m[j].x,
                    k.attach_world_m[j].y,
                    k.attach_world_m[j].z,
                ]
            };
            assert_eq!(got.n, kin.n);
            for j in 0..kin.n {
                let (g, w) = (fields(&got, j), fields(&kin, j));
                assert!(
                    g.iter().zip(&w).all(|(a, b)| same(*a, *b)),
                    "{i} {j}: {g:?} {w:?}"
                );
            }
            assert_eq!(block.solved(i), want.is_ok());
            match (block.tensions(i, m), want) {
                (Ok(g), Ok(w)) => {
                    assert!(same(g.pivot_ratio, w.pivot_ratio), "{i}");
                    for j in 0..w.n {
                        assert!(same(g.tension_n[j], w.tension_n[j]), "{i} {j}");
                    }
                }
                (Err(g), Err(w)) => {
                    assert!(same(g.pivot_ratio, w.pivot_ratio), "{i}");
                    assert_eq!(g.position_m, w.position_m);
                    singular += 1;
                }
                (g, w) => panic!("sample {i}: {g:?} vs {w:?}"),
            }
        }
        assert_rates_are_scalar(robot, motions);
        singular
    }

    /// [`inverse_dynamics_rates_block`] equals [`tensions_with_rate`] bit
    /// for bit (tensions, static verdict, rates), the later motions the
    /// next ones of `motions` (rotating where those rotate), forward and
    /// backward steps, with and without a static check.
    fn assert_rates_are_scalar(robot: &Robot, motions: &[Motion]) {
        let n = motions.len();
        let later: Vec<Motion> = (0..n).map(|i| motions[(i + 1) % n]).collect();
        let dt: Vec<f64> = (0..n).map(|i| [1e-6, -1e-6, 2.5e-4][i % 3]).collect();
        let mut kin = CableKinematics::ZERO;
        for lower in [None, Some(0.0), Some(2.0)] {
            let req = RateRequest {
                later: &later,
                dt_s: &dt,
                static_lower: lower,
            };
            let mut block = SampleBlock::new();
            inverse_dynamics_rates_block(robot, motions, &req, &mut block);
            let mut portable = block.clone();
            block_for_kind::<true>(robot, motions, Some(&req), &mut portable);
            assert_eq!(format!("{portable:?}"), format!("{block:?}"));
            for (i, m) in motions.iter().enumerate() {
                crate::kinematics::cable_kinematics_into(robot, m, &mut kin);
                let (ten, held, rate) = tensions_with_rate(robot, &kin, m, &later[i], dt[i], lower);
                assert_eq!(block.held(i), held, "{i} {lower:?}");
                assert_eq!(block.solved(i), ten.is_ok(), "{i}");
                match (block.tension_rate(i), rate) {
                    (Some(g), Some(w)) => {
                        for j in 0..kin.n {
                            assert!(same(g[j], w[j]), "{i} {j}: {} {}", g[j], w[j]);
                        }
                    }
                    (None, None) => {}
                    (g, w) => panic!("sample {i}: {g:?} vs {w:?}"),
                }
                if let (Ok(w), Ok(g)) = (ten, block.tensions(i, m)) {
                    for j in 0..kin.n {
                        assert!(same(g.tension_n[j], w.tension_n[j]), "{i} {j}");
                    }
                }
            }
        }
    }

    /// A motion from 16 numbers in [−1, 1]: position about `centre`,
    /// velocity, acceleration, and (for rotating platforms, when `spin`)
    /// an orientation and angular rates.
    fn motion(kind: PlatformKind, centre: Vector3<f64>, u: &[f64], spin: bool) -> Motion {
        let v = |k: usize, s: f64| Vector3::new(u[k], u[k + 1], u[k + 2]) * s;
        let mut m = Motion::rest(Pose::at(centre + v(0, 1.0)));
        m.velocity_mps = v(3, 2.0);
        m.acceleration_mps2 = v(6, 10.0);
        if kind != PlatformKind::PointMass && spin {
            let axis = if kind == PlatformKind::Planar {
                Vector3::z()
            } else {
                v(9, 1.0) + Vector3::new(0.0, 0.0, 1e-3)
            };
            let axis = axis.normalize();
            m.pose.orientation = quat::axis_angle(&axis, 0.5 * u[12]);
            m.angular_velocity_rps = axis * (2.0 * u[13]);
            m.angular_acceleration_rps2 = axis * (5.0 * u[14]);
        } else if kind == PlatformKind::Rigid {
            m.pose.orientation = quat::from_tilt_torsion(0.3 * u[12], 0.2 * u[13], 0.0);
        }
        m
    }

    fn robots() -> [(Robot, Vector3<f64>); 3] {
        [
            (Robot::laval_3dof(), Vector3::new(0.0, 0.0, -1.2)),
            (Robot::laval_planar(1.0), Vector3::new(1.5, 0.2, 0.0)),
            (Robot::laval_6dof(0.035), Vector3::new(0.0, 0.0, -1.4)),
        ]
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        /// Random motions of the three square robots, translating and
        /// rotating, mixed within a block and of every block length (the
        /// pivot order differs from sample to sample; poses outside the
        /// workspace give negative tensions).
        #[test]
        fn block_equals_scalar_path(
            u in proptest::collection::vec(-1.0..1.0f64, 16 * 23),
            spins in proptest::collection::vec(any::<bool>(), 23),
            len in 1usize..=23,
        ) {
            for (robot, centre) in robots() {
                let motions: Vec<Motion> = (0..len)
                    .map(|i| motion(robot.kind, centre, &u[16 * i..16 * i + 16], spins[i]))
                    .collect();
                assert_block_is_scalar(&robot, &motions);
            }
        }
    }

    /// Near-singular and singular poses (in the anchor plane, on an
    /// anchor, the cable directions nearly coplanar, a zero column), a
    /// full block, lanes of one chunk that disagree on singularity.
    #[test]
    fn block_equals_scalar_path_at_singular_poses() {
        for (robot, centre) in robots() {
            // Attachment 0 on its anchor (identity orientation).
            let (a0, b0) = (robot.cables[0].attach_m, robot.cables[0].base_m);
            let mut motions = Vec::new();
            for k in 0..BLOCK {
                let s = k as f64 / BLOCK as f64;
                let p = match k % 4 {
                    // Towards the attachments in the anchor plane z = 0.
                    0 => Vector3::new(0.1 * s, 0.05, -a0.z - 1e-9 * s),
                    1 => centre + Vector3::new(0.2 * s, -0.1, 0.0),
                    // Onto and near anchor 0 (a zero cable vector: NaN).
                    2 => b0 - a0 + Vector3::new(0.0, 0.0, -1e-300 * s),
                    _ => centre * (1e-12 * s),
                };
                let mut m = Motion::rest(Pose::at(p));
                m.acceleration_mps2 = Vector3::new(s, -s, 0.5);
                motions.push(m);
            }
            let singular = assert_block_is_scalar(&robot, &motions);
            assert!(
                (4..BLOCK - 4).contains(&singular),
                "{:?}: {singular}",
                robot.kind
            );
        }
    }

    /// The verification grid's blocks of the hot-path benches' periodic
    /// trajectories (the recurrence's motions, shifted to the midpoints).
    #[test]
    fn block_equals_scalar_path_on_periodic_grids() {
        use crate::trajectory::{Periodic, Trajectory, periodic};
        let (c, s) = periodic::ellipse(1.0, 0.6, std::f64::consts::FRAC_PI_6, 0.4);
        let ellipse = |centre: Vector3<f64>, orientation| Periodic {
            center_m: centre,
            cos_m: c,
            sin_m: s,
            omega_rps: 2.5573,
            cycles: 1.0,
            orientation,
        };
        let cases = [
            (
                Robot::laval_3dof(),
                ellipse(
                    Vector3::new(0.0, 0.0, -1.2),
                    nalgebra::UnitQuaternion::identity(),
                ),
            ),
            (
                Robot::laval_6dof(0.035),
                ellipse(
                    Vector3::new(0.0, 0.0, -1.5),
                    quat::from_tilt_torsion(0.3, 0.2, 0.0),
                ),
            ),
        ];
        for (robot, traj) in cases {
            let mut motions = [traj.motion(0.0); BLOCK];
            for first in (0..2500).step_by(BLOCK) {
                for shift in [0.0, 1e-6, -0.5e-3] {
                    traj.motions_on_shifted_grid(1e-3, first, shift, &mut motions);
                    assert_eq!(assert_block_is_scalar(&robot, &motions), 0);
                }
            }
        }
    }
}
