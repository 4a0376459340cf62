//! Swivelling base pulleys: where the cable leaves the pulley, its
//! direction, and the length the winch winds (free length plus the arc on
//! the pulley), with its rate and acceleration. Beyond the thesis (its
//! cables leave from fixed points); the model is the one of CASPR's
//! `base_rotating_pulley` and of WireX (Pott, *Cable-Driven Parallel
//! Robots*, 2018, Sec. 7.x), derived in `docs/equations.md` ("Pulleys").
//!
//! Notation, for one cable: `D` the point where the cable enters the pulley
//! (the cable's `base_m`), `u` the unit swivel axis (the direction the cable
//! travels into the pulley), `r` the radius, `A = p + Q a` the attachment
//! in the fixed frame, `d = A − D`.
//!
//! ```text
//! d_⊥ = d − (d·u) u,  w = d_⊥/|d_⊥|        the pulley plane is span(w, u)
//! M   = D + r w                             pulley centre
//! x = |d_⊥| − r,  y = d·u,  s = √(x² + y²)  A relative to M in (w, u)
//! ℓ   = √(s² − r²)                          free length (tangent from A)
//! θ_C = atan2(y, x) + atan2(ℓ, r)           exit point angle about M
//! C   = M + r (cos θ_C w + sin θ_C u)       exit point
//! e   = (A − C)/ℓ = sin θ_C w − cos θ_C u   unit direction, exit → platform
//! β   = π − θ_C                             wrap angle (from D, where θ = π)
//! L   = ℓ + r β                             length the winch winds
//! ```
//!
//! The gradient of `L` with respect to `A` is `e` (the cable is taut over
//! a frictionless pulley), so `L̇ = e·Ȧ` as without a pulley. Its Hessian,
//! with `n = u × w` the pulley plane's normal, is
//! `H = (I − e eᵀ − n nᵀ)/ℓ + (e·w)/|d_⊥| n nᵀ`: in-plane motion turns the
//! free segment about `C` (as a point-to-point cable of length `ℓ`), motion
//! along `n` swivels the pulley by `δγ = δA·n/|d_⊥|`, turning `e` about `u`.
//! Hence `L̈ = e·Ä + Ȧᵀ H Ȧ`. With `r → 0` these are the point-to-point
//! formulas (`(e·w)/|d_⊥| → 1/ℓ`).
//!
//! The geometry exists while `A` is off the swivel axis (`|d_⊥| > 0`) and
//! outside the pulley (`s > r`); then `0 ≤ β < 2π` (`A` is never behind the
//! tangent at `D`, since `x > −r`). Elsewhere every output is NaN, which
//! verification reports as a singular pose.

use crate::robot::Pulley;
use nalgebra::Vector3;
use std::f64::consts::PI;

/// The pulley geometry of one cable at one attachment position.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PulleyGeometry {
    /// `C`, where the cable leaves the pulley, fixed frame [m].
    pub exit_m: Vector3<f64>,
    /// `M`, the pulley centre [m].
    pub centre_m: Vector3<f64>,
    /// `e`, the unit direction from `C` to the attachment.
    pub unit: Vector3<f64>,
    /// `ℓ = |A − C|` [m].
    pub free_length_m: f64,
    /// `β`, the angle the cable wraps on the pulley [rad].
    pub wrap_rad: f64,
    /// `L = ℓ + r β`, the length the winch winds [m].
    pub length_m: f64,
    /// `n = u × w`, the pulley plane's unit normal.
    pub normal: Vector3<f64>,
    /// `(e·w)/|d_⊥|`, the swivel term of the Hessian [1/m].
    pub swivel_curvature_pm: f64,
}

impl PulleyGeometry {
    /// `L̈ = e·Ä + Ȧᵀ H Ȧ` for attachment velocity `Ȧ` and acceleration `Ä`
    /// (module docs).
    #[inline]
    pub fn length_accel(&self, a_dot: &Vector3<f64>, a_ddot: &Vector3<f64>) -> f64 {
        let along = self.unit.dot(a_dot);
        let normal = self.normal.dot(a_dot);
        self.unit.dot(a_ddot)
            + (a_dot.norm_squared() - along * along - normal * normal) / self.free_length_m
            + self.swivel_curvature_pm * normal * normal
    }
}

/// The geometry of a cable entering `pulley` at `entry_m` and attached at
/// `attach_m` (both fixed frame); NaN where it does not exist (module docs).
pub fn geometry(
    pulley: &Pulley,
    entry_m: &Vector3<f64>,
    attach_m: &Vector3<f64>,
) -> PulleyGeometry {
    let (u, r) = (pulley.axis, pulley.radius_m);
    let d = attach_m - entry_m;
    let y = d.dot(&u);
    let d_perp = d - u * y;
    let radial = d_perp.norm();
    let x = radial - r;
    let s2 = x * x + y * y;
    let l2 = s2 - r * r;
    let w = d_perp / radial;
    let theta = y.atan2(x) + l2.sqrt().atan2(r);
    let wrap = PI - theta;
    // Off the axis (relative to the geometry's size) and outside the pulley
    // (`wrap ≥ 0` then holds; checked against round-off).
    if !(radial > 1e-12 * (radial + y.abs() + r) && l2 > 0.0 && wrap >= 0.0) {
        return PulleyGeometry {
            exit_m: Vector3::repeat(f64::NAN),
            centre_m: Vector3::repeat(f64::NAN),
            unit: Vector3::repeat(f64::NAN),
            free_length_m: f64::NAN,
            wrap_rad: f64::NAN,
            length_m: f64::NAN,
            normal: Vector3::repeat(f64::NAN),
            swivel_curvature_pm: f64::NAN,
        };
    }
    let free = l2.sqrt();
    let (sin_t, cos_t) = theta.sin_cos();
    let centre = entry_m + w * r;
    let unit = w * sin_t - u * cos_t;
    PulleyGeometry {
        exit_m: centre + (w * cos_t + u * sin_t) * r,
        centre_m: centre,
        unit,
        free_length_m: free,
        wrap_rad: wrap,
        length_m: free + r * wrap,
        normal: u.cross(&w),
        swivel_curvature_pm: unit.dot(&w) / radial,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn pulley(axis: [f64; 3], r: f64) -> Pulley {
        Pulley {
            axis: Vector3::from(axis).normalize(),
            radius_m: r,
        }
    }

    /// An independent construction: the pulley plane from the axis and the
    /// attachment, the centre one radius off the axis, the exit point as the
    /// tangent point seen from the attachment (the one on the far side of
    /// the entry point), the wrap as the angle swept from the entry point.
    fn construction(p: &Pulley, entry: Vector3<f64>, a: Vector3<f64>) -> (Vector3<f64>, f64) {
        let u = p.axis;
        let normal = u.cross(&(a - entry)).normalize();
        let towards = normal.cross(&u); // in plane, ⊥ u, towards the attachment
        let m = entry + towards * p.radius_m;
        let am = a - m;
        let dist = am.norm();
        // Tangent points: angle acos(r/dist) either side of M→A.
        let base = am / dist;
        let alpha = (p.radius_m / dist).acos();
        let perp = normal.cross(&base);
        let candidates = [1.0, -1.0]
            .map(|sgn: f64| m + (base * alpha.cos() + perp * (sgn * alpha.sin())) * p.radius_m);
        // The cable travels along u at the entry point, turning towards
        // `towards`: it rotates about −normal... pick the tangent point whose
        // cable direction continues that rotation.
        let travel_at = |c: Vector3<f64>| {
            let rad = (c - m) / p.radius_m;
            // Direction of travel on the circle at c: rotating the entry
            // travel direction u (at radius −towards) by the same sense.
            let sense = (-towards).cross(&u); // rotation axis of the wrap
            sense.cross(&rad)
        };
        let c = candidates
            .into_iter()
            .find(|c| travel_at(*c).dot(&(a - c)) > 0.0)
            .unwrap();
        let sense = (-towards).cross(&u);
        let from = -towards;
        let to = (c - m) / p.radius_m;
        let mut ang = from.cross(&to).dot(&sense).atan2(from.dot(&to));
        if ang < 0.0 {
            ang += 2.0 * PI;
        }
        (c, ang)
    }

    #[test]
    fn matches_a_geometric_construction() {
        let cases = [
            (
                [0.0, 0.0, 1.0],
                0.045,
                [1.659, -2.85, 3.221],
                [0.16, 0.14, 1.105],
            ),
            ([0.0, 0.0, 1.0], 0.1, [0.0, 0.0, 0.0], [0.5, 0.3, -2.0]),
            ([0.0, 0.0, 1.0], 0.1, [0.0, 0.0, 0.0], [2.0, -0.3, 0.5]),
            ([0.3, -0.2, 0.9], 0.2, [1.0, 2.0, 3.0], [-1.0, 0.5, 0.2]),
            ([0.0, 0.0, -1.0], 0.05, [1.0, 1.0, 0.0], [0.0, 0.0, 1.5]),
            ([1.0, 0.0, 0.0], 0.08, [-3.0, 0.0, 2.0], [0.2, 0.4, 0.1]),
        ];
        for (axis, r, entry, a) in cases {
            let p = pulley(axis, r);
            let (entry, a) = (Vector3::from(entry), Vector3::from(a));
            let g = geometry(&p, &entry, &a);
            let (c, wrap) = construction(&p, entry, a);
            assert_relative_eq!(g.exit_m, c, epsilon = 1e-12);
            assert_relative_eq!(g.wrap_rad, wrap, epsilon = 1e-12);
            assert_relative_eq!(g.free_length_m, (a - c).norm(), epsilon = 1e-12);
            assert_relative_eq!(g.unit, (a - c).normalize(), epsilon = 1e-12);
            assert_relative_eq!(g.length_m, (a - c).norm() + r * wrap, epsilon = 1e-12);
            // The cable is tangent at C and C is on the pulley circle.
            assert_relative_eq!((c - g.centre_m).norm(), r, epsilon = 1e-12);
            assert!(((c - g.centre_m).dot(&g.unit)).abs() < 1e-12);
        }
    }

    #[test]
    fn gradient_and_hessian_match_finite_differences() {
        let p = pulley([0.2, -0.1, 1.0], 0.15);
        let entry = Vector3::new(2.0, -1.0, 3.0);
        for a in [
            Vector3::new(0.3, 0.2, 0.5),
            Vector3::new(1.9, -0.8, 0.1),
            Vector3::new(4.0, 1.0, 3.5),
        ] {
            let g = geometry(&p, &entry, &a);
            let h = 1e-6;
            for k in 0..3 {
                let dk = Vector3::ith(k, h);
                let lp = geometry(&p, &entry, &(a + dk)).length_m;
                let lm = geometry(&p, &entry, &(a - dk)).length_m;
                assert_relative_eq!((lp - lm) / (2.0 * h), g.unit[k], epsilon = 1e-8);
            }
            // Second derivative along a direction v: vᵀHv, via length_accel
            // with Ä = 0.
            let v = Vector3::new(0.7, -0.4, 0.59);
            let (lp, l0, lm) = (
                geometry(&p, &entry, &(a + v * 1e-4)).length_m,
                g.length_m,
                geometry(&p, &entry, &(a - v * 1e-4)).length_m,
            );
            let fd = (lp - 2.0 * l0 + lm) / 1e-8;
            assert_relative_eq!(g.length_accel(&v, &Vector3::zeros()), fd, epsilon = 1e-5);
        }
    }

    #[test]
    fn degenerate_geometry_is_nan() {
        let p = pulley([0.0, 0.0, 1.0], 0.1);
        let o = Vector3::zeros();
        // On the swivel axis, and inside the pulley (twice).
        for a in [[0.0, 0.0, -1.0], [0.1, 0.0, 0.01], [0.15, 0.0, -0.02]] {
            assert!(geometry(&p, &o, &Vector3::from(a)).length_m.is_nan());
        }
    }
}
