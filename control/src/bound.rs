//! The least residual swing that *any* time law on the path can leave when it ends by a
//! given time: a yardstick from the linear pendulum alone, not from any controller.
//!
//! Why: the random-path study holds drc-plus to a residual goal and to a completion limit at
//! once. On a short move under a long cable no law that stays on the path can meet both; this
//! bound says which cases those are, so a failure there is told from a controller's fault.
//!
//! The argument (eq. (5), `h θ̈ + g θ = −q̈`, from rest). Once the platform is at rest again,
//! the swing along any horizontal unit direction `n` is a free oscillation of amplitude
//! `|H(ω)| |U(ω)| / h`, where `U(ω) = ∫ u(t) e^{−iωt} dt`, `u = n·ṙ` the reference's velocity
//! along `n`, and `H(ω) = ω_c² / (ω_c + iω)²` the inner position loop, so
//! `|H| = ω_c² / (ω_c² + ω²)`. The reference stays on the path, `ṙ = β(l) l̇` with `l̇` within
//! its limits, so at every instant `u` lies in `[lo_n, hi_n]`, the extremes of `(n·β(l)) l̇`
//! over the path; and `∫₀ᵀ u dt = n·(end − start)` if the law has ended by `T`. Every law is
//! in this set (and more besides), so the least `|U(ω)|` over it bounds every law's.
//!
//! That least value is the distance from 0 to a convex set of complex numbers, which is the
//! largest over directions `e^{iφ}` of the least `Re(e^{−iφ} U)`; each of those is a linear
//! programme in `u` whose solution is bang-bang: `hi_n` where `cos(ωt + φ)` is smallest,
//! `lo_n` elsewhere, the measure of the first set fixed by the displacement. The bound is the
//! largest over directions `n` and `φ`; the swing's norm is at least its part along `n`.
//!
//! What it leaves out: the cable's nonlinearity (the spherical pendulum) and the platform's
//! lag still decaying when the residual window opens; the property test
//! `no_simulated_run_leaves_less_than_the_bound` measures both against the simulator.

use crate::path::PlannedPath;
use nalgebra::Vector2;

/// Time cells on `[0, T]` over which the bang-bang programme is solved.
const TIME_CELLS: usize = 4000;
/// Directions `φ` of the complex plane scanned for the separating line.
const PHASE_STEPS: usize = 720;
/// Horizontal directions `n` scanned (over the whole circle: `lo_n`, `hi_n` need not be
/// symmetric).
const DIRECTION_STEPS: usize = 360;
/// Samples of `β(l)` along the path for `lo_n`, `hi_n` (plus the middle of every polyline
/// segment).
const BETA_SAMPLES: usize = 4000;

/// The least residual swing amplitude (rad) any law on `path` leaves once the reference has
/// reached the end by `end_s` (s after the motion start) and stays there, with the platform
/// behind an inner loop of bandwidth `loop_omega` (rad/s), a cable of `cable_length` (m),
/// gravity `g` and the path rate `l̇` within `ldot` = (min, max). `None`: no law within those
/// rates reaches the end by `end_s` at all.
pub fn least_residual(
    path: &PlannedPath,
    cable_length: f64,
    g: f64,
    loop_omega: f64,
    ldot: (f64, f64),
    end_s: f64,
) -> Option<f64> {
    let w = (g / cable_length).sqrt();
    let betas = beta_samples(path);
    let displacement = path.position(path.end()) - path.start();
    let dt = end_s / TIME_CELLS as f64;
    if !dt.is_finite() || dt <= 0.0 || !w.is_finite() {
        return None;
    }
    // For each φ: ∫ cos(ωt + φ) dt over each cell, sorted, and its running sums.
    let sorted: Vec<(f64, Vec<f64>)> = (0..PHASE_STEPS)
        .map(|k| {
            let phi = std::f64::consts::TAU * k as f64 / PHASE_STEPS as f64;
            let at = |i: usize| (w * i as f64 * dt + phi).sin() / w;
            let mut g: Vec<f64> = (0..TIME_CELLS).map(|i| at(i + 1) - at(i)).collect();
            let total = g.iter().sum();
            g.sort_by(f64::total_cmp);
            let mut run = Vec::with_capacity(TIME_CELLS + 1);
            run.push(0.0);
            for v in &g {
                run.push(run[run.len() - 1] + v);
            }
            (total, run)
        })
        .collect();
    let mut best = 0.0_f64;
    for j in 0..DIRECTION_STEPS {
        let a = std::f64::consts::TAU * j as f64 / DIRECTION_STEPS as f64;
        let n = Vector2::new(a.cos(), a.sin());
        let (mut lo, mut hi) = (0.0_f64, 0.0_f64);
        for b in &betas {
            let s = n.dot(b);
            for r in [ldot.0 * s, ldot.1 * s] {
                lo = lo.min(r);
                hi = hi.max(r);
            }
        }
        let delta = n.dot(&displacement);
        // u = lo everywhere, then hi on a set of this measure (s): ∫u = delta.
        let extra = delta - lo * end_s;
        let span = hi - lo;
        if extra < -1e-12 || extra > span * end_s + 1e-12 {
            return None; // along n the reference cannot cover delta by end_s
        }
        if span <= 0.0 {
            continue;
        }
        let cells = (extra / span / dt).clamp(0.0, TIME_CELLS as f64);
        let whole = cells.floor() as usize;
        // u held constant over each cell is a restriction; it costs at most span·ω dt²/2 in
        // each cell where the best law switches, and `cos ≤ c` switches at most
        // 2 (ωT/2π + 2) times on [0, T].
        let switches = 2.0 * (w * end_s / std::f64::consts::TAU + 2.0);
        let slack = switches * span * w * dt * dt / 2.0;
        for (total, run) in &sorted {
            let part = if whole < TIME_CELLS { (cells - whole as f64) * (run[whole + 1] - run[whole]) } else { 0.0 };
            let least = lo * total + span * (run[whole] + part) - slack;
            best = best.max(least);
        }
    }
    let lag = loop_omega * loop_omega / (loop_omega * loop_omega + w * w);
    Some(lag * best / cable_length)
}

/// [`least_residual`] for a scenario's path, true cable, inner loop and DRC rate limits.
pub fn least_residual_of(sc: &crate::scenario::Scenario, end_s: f64) -> Option<f64> {
    let lim = &sc.controller.limits;
    least_residual(&sc.path, sc.plant.cable_length, sc.plant.g, sc.plant.omega, (lim.ldot_min, lim.ldot_max), end_s)
}

/// `β(l)` along the path: a fine grid, plus the middle of every polyline segment so that a
/// short segment is never stepped over.
fn beta_samples(path: &PlannedPath) -> Vec<Vector2<f64>> {
    let end = path.end();
    let mut out: Vec<Vector2<f64>> =
        (0..BETA_SAMPLES).map(|i| path.beta(end * (i as f64 + 0.5) / BETA_SAMPLES as f64)).collect();
    if let PlannedPath::Polyline(p) = path {
        for w in p.knots().windows(2) {
            out.push(path.beta(0.5 * (w[0] + w[1])));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::path::Polyline;

    const G: f64 = 9.81;
    const LOOP: f64 = 40.0;

    fn straight(length: f64, speed: f64) -> PlannedPath {
        PlannedPath::Polyline(
            Polyline::with_axis_speed(vec![Vector2::zeros(), Vector2::new(length, 0.0)], speed).unwrap(),
        )
    }

    fn lag(h: f64) -> f64 {
        LOOP * LOOP / (LOOP * LOOP + G / h)
    }

    /// With `l̇ ∈ [0, 1]` and the end due at the plan's own end, the plan is the only law:
    /// the bound is the plan's own residual, `|H| v · 2|sin(ωT/2)| / (ω h)`, in closed form.
    #[test]
    fn with_no_slack_the_bound_is_the_plans_own_residual() {
        for (len, v, h) in [(0.5, 0.2, 1.0), (1.2, 0.1, 2.5), (0.3, 0.3, 0.4)] {
            let path = straight(len, v);
            let t = path.end();
            let w = (G / h).sqrt();
            let exact = lag(h) * v * 2.0 * (w * t / 2.0).sin().abs() / (w * h);
            let b = least_residual(&path, h, G, LOOP, (0.0, 1.0), t).unwrap();
            assert!((b - exact).abs() <= 0.01 * exact + 1e-6, "{len} {v} {h}: {b} vs {exact}");
        }
    }

    /// A law that never goes back and ends within half a period of its start cannot cancel:
    /// all of `u ≥ 0` sits within `|ωt − ωT/2| < π/2`, so `|U| ≥ Δ cos(ωT/2)`.
    #[test]
    fn a_forward_law_shorter_than_half_a_period_keeps_the_cosine_bound() {
        let h = 2.0;
        let w = (G / h).sqrt();
        let path = straight(0.2, 0.3);
        for t in [0.8, 1.0, 1.3] {
            assert!(w * t < std::f64::consts::PI);
            let floor = lag(h) * 0.2 * (w * t / 2.0).cos() / h;
            let b = least_residual(&path, h, G, LOOP, (0.0, 1.0), t).unwrap();
            assert!(b >= 0.99 * floor, "{t}: {b} < {floor}");
        }
    }

    /// The zero-vibration shaper (half the move, half a period later the other half) leaves
    /// nothing by the plan plus half a period, so the bound must be (nearly) zero there;
    /// and a law cannot end before the plan does.
    #[test]
    fn a_shaped_law_leaves_nothing_and_no_law_beats_the_plan() {
        let (h, v, len) = (1.5, 0.2, 0.6);
        let path = straight(len, v);
        let half_period = std::f64::consts::PI / (G / h).sqrt();
        let b = least_residual(&path, h, G, LOOP, (0.0, 1.0), path.end() + half_period * 1.01).unwrap();
        let plan = least_residual(&path, h, G, LOOP, (0.0, 1.0), path.end()).unwrap();
        assert!(b < 0.01 * plan, "{b} vs plan {plan}");
        assert_eq!(least_residual(&path, h, G, LOOP, (0.0, 1.0), 0.9 * path.end()), None);
    }

    /// Going back along the path (`l̇ ≥ −1`) can only help: the bound never rises, and on a
    /// short move with time to spare it falls.
    #[test]
    fn reversing_never_raises_the_bound() {
        let (h, v, len) = (2.0, 0.3, 0.15);
        let path = straight(len, v);
        for f in [1.2, 1.6, 2.0, 3.0] {
            let t = f * path.end();
            let fwd = least_residual(&path, h, G, LOOP, (0.0, 1.0), t).unwrap();
            let both = least_residual(&path, h, G, LOOP, (-1.0, 1.0), t).unwrap();
            assert!(both <= fwd + 1e-9, "{f}: {both} > {fwd}");
        }
        let t = 3.0 * path.end();
        assert!(
            least_residual(&path, h, G, LOOP, (-1.0, 1.0), t).unwrap()
                < 0.5 * least_residual(&path, h, G, LOOP, (0.0, 1.0), t).unwrap()
        );
    }
}
