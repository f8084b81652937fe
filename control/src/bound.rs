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
use nalgebra::{Matrix2, Vector2};
use std::f64::consts::FRAC_PI_2;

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
/// Time cells of [`least_residual_in_order`]'s coarse search (the scan and the climb) and
/// of its fine one (the best `A` found), for ends within `ORDERED_MAX_PERIODS` swing
/// periods of the start (beyond, the bound in order is 0).
const ORDERED_COARSE_STEPS: usize = 600;
const ORDERED_FINE_STEPS: usize = 8000;
const ORDERED_MAX_PERIODS: f64 = 6.0;
/// Its scan: directions `n` over half the circle (besides every polyline segment's
/// normal), phases over the whole, and the second singular value relative to the first.
const ORDERED_DIRECTIONS: usize = 12;
const ORDERED_PHASES: usize = 24;
const ORDERED_SECOND_RANK: [f64; 3] = [0.0, 1.0, -1.0];
/// The supergradient climb: from this many of the scan's best, this many steps of this
/// size (nuclear norm, shrinking as 1/√step).
const ORDERED_STARTS: usize = 3;
const ORDERED_ASCENT_STEPS: usize = 40;
const ORDERED_ASCENT_STEP: f64 = 0.3;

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

/// The larger of [`least_residual`] and [`least_residual_in_order`] for a scenario's path,
/// true cable, inner loop and DRC rate limits: both bound every law, so their maximum does.
pub fn least_residual_of(sc: &crate::scenario::Scenario, end_s: f64) -> Option<f64> {
    let lim = &sc.controller.limits;
    least_residual_both(sc, (lim.ldot_min, lim.ldot_max), end_s)
}

/// The larger of the relaxed and the in-order bound for a scenario's path, true cable and
/// inner loop, with the path rate within `ldot`.
fn least_residual_both(sc: &crate::scenario::Scenario, ldot: (f64, f64), end_s: f64) -> Option<f64> {
    let p = &sc.plant;
    let relaxed = least_residual(&sc.path, p.cable_length, p.g, p.omega, ldot, end_s)?;
    let in_order = least_residual_in_order(&sc.path, p.cable_length, p.g, p.omega, ldot, end_s);
    Some(in_order.map_or(relaxed, |o| o.max(relaxed)))
}

/// [`least_residual_of`] for the laws that never go back along the path (`l̇ ∈ [0, l̇_max]`):
/// the larger of the relaxed and the in-order bound for them. drc-plus plans only such laws
/// (dwells and slow-downs; its DRC correction and plain DRC may step back), so where this is
/// above the goal and [`least_residual_of`] is not, only a law that goes back along the path
/// could meet the goal in time.
pub fn least_residual_forward_of(sc: &crate::scenario::Scenario, end_s: f64) -> Option<f64> {
    least_residual_both(sc, (0.0, sc.controller.limits.ldot_max), end_s)
}

/// [`least_residual`] with the path taken in order: the reference is at `r(l(t))`, one
/// point of the path at a time, so what it has not reached yet it cannot move along, and
/// each segment's motion must cancel within the time the law spends on it.
///
/// Why: [`least_residual`] lets `u` take any value in `[lo_n, hi_n]` at any instant, as if
/// the reference could move along the last segment before the first, and it bounds one
/// direction `n` at a time, each of which a law may cancel on its own. On a short move of
/// two segments at an angle under a long cable that gives 0 where no law comes near: each
/// segment's motion cancels only if it spans about half a period, one after the other
/// (random-191: 2.6× the plan for a forward law).
///
/// The argument. With `P = Re U`, `Q = Im U` (`U = ∫ ṙ e^{−iωt} dt ∈ ℂ²`), the residual's
/// largest swing is `|H|/h` times `max_n |n·U|`, the largest singular value of the real
/// 2×2 matrix `M = [P Q]`. For every `A` of nuclear norm (sum of singular values) ≤ 1,
/// `σ_max(M) ≥ tr(AᵀM) = ∫ W(t)·dr(t)`, `W = A₁ cos ωt − A₂ sin ωt`: linear in the law,
/// so its least over all laws is a shortest path. Time is cut in cells, `l` on a grid of
/// `dl ≥ l̇_max dt`: every law, rounded to the nearest grid point at the cells' ends, steps
/// at most `⌈l̇_max dt/dl⌉` forward and `⌈|l̇_min| dt/dl⌉` back per cell, so it is one of
/// the paths searched, and its sum differs from its integral by at most a slack (the
/// rounding, and `W`'s change over a cell; `OrderGrid::least`) that is taken off. Any `A`
/// gives a bound; the search climbs the (concave) least over laws by projected
/// supergradient steps from the best of a scan, on a coarse grid, and takes the best `A`
/// again on a fine one. Over all `A` this is the least `σ_max` over the convex hull of the
/// laws' `M`, so a set of laws that only cancel between them is not ruled out.
///
/// `None` where no law within those rates reaches the end by `end_s`; 0 (the trivial bound)
/// where `end_s` spans more than `ORDERED_MAX_PERIODS` periods: there every segment has
/// time to cancel on its own, and the grid would be too coarse for the slack to leave
/// anything.
pub fn least_residual_in_order(
    path: &PlannedPath,
    cable_length: f64,
    g: f64,
    loop_omega: f64,
    ldot: (f64, f64),
    end_s: f64,
) -> Option<f64> {
    let w = (g / cable_length).sqrt();
    if !(end_s.is_finite() && end_s > 0.0 && w.is_finite() && ldot.1 > 0.0) || path.end() > ldot.1 * end_s {
        return None;
    }
    if end_s * w / std::f64::consts::TAU > ORDERED_MAX_PERIODS {
        return Some(0.0);
    }
    let betas = beta_samples(path);
    let beta_max = betas.iter().map(|b| b.norm()).fold(0.0, f64::max);
    // How far the reference travels over the path once (m): on a polyline, its length.
    let length = match path {
        PlannedPath::Polyline(p) => p.points().windows(2).map(|s| (s[1] - s[0]).norm()).sum(),
        PlannedPath::FigureEight(_) => beta_max * path.end(),
    };
    let coarse = OrderGrid::new(path, ldot, end_s, ORDERED_COARSE_STEPS, w, beta_max, length)?;
    let fine = OrderGrid::new(path, ldot, end_s, ORDERED_FINE_STEPS, w, beta_max, length)?;
    // The scan: rank one (`n` along a direction or a segment's normal, any phase), and the
    // two ranks at equal weight (both axes at once, at any relative phase).
    let mut angles: Vec<f64> =
        (0..ORDERED_DIRECTIONS).map(|j| std::f64::consts::PI * j as f64 / ORDERED_DIRECTIONS as f64).collect();
    if let PlannedPath::Polyline(p) = path {
        angles.extend(p.points().windows(2).map(|s| (s[1] - s[0]).y.atan2((s[1] - s[0]).x) + FRAC_PI_2));
    }
    let rot = |a: f64| Matrix2::new(a.cos(), -a.sin(), a.sin(), a.cos());
    let mut scan: Vec<(f64, Matrix2<f64>)> = Vec::new();
    for &a in &angles {
        for k in 0..ORDERED_PHASES {
            let b = std::f64::consts::TAU * k as f64 / ORDERED_PHASES as f64;
            for second in ORDERED_SECOND_RANK {
                let d = Matrix2::new(1.0, 0.0, 0.0, second) / (1.0 + second.abs());
                let m = rot(a) * d * rot(b);
                scan.push((coarse.least_value(&m), m));
            }
        }
    }
    let mut best = scan.iter().map(|s| s.0).fold(0.0, f64::max);
    scan.sort_by(|x, y| y.0.total_cmp(&x.0));
    let mut top = scan[0].1;
    for &(_, start) in scan.iter().take(ORDERED_STARTS) {
        let (mut a, mut a_best, mut v_best) = (start, start, f64::NEG_INFINITY);
        for i in 0..ORDERED_ASCENT_STEPS {
            let (v, m) = coarse.least(&a);
            if v > v_best {
                (a_best, v_best) = (a, v);
            }
            let norm = m.norm();
            if norm <= 0.0 {
                break;
            }
            a = onto_nuclear_ball(a + m * (ORDERED_ASCENT_STEP / ((i + 1) as f64).sqrt() / norm));
        }
        if v_best > best {
            (best, top) = (v_best, a_best);
        }
    }
    best = best.max(fine.least(&top).0);
    let lag = loop_omega * loop_omega / (loop_omega * loop_omega + w * w);
    Some(lag * best.max(0.0) / cable_length)
}

/// The nearest matrix of nuclear norm ≤ 1: its singular values projected onto
/// `{s ≥ 0, s₁ + s₂ ≤ 1}`. (Zero, trivially inside, if the decomposition fails: a matrix
/// outside the ball would not give a bound.)
fn onto_nuclear_ball(m: Matrix2<f64>) -> Matrix2<f64> {
    let svd = m.svd(true, true);
    let (Some(u), Some(v_t)) = (svd.u, svd.v_t) else { return Matrix2::zeros() };
    let (a, b) = (svd.singular_values[0].max(0.0), svd.singular_values[1].max(0.0));
    // Shift both down by the same amount until they sum to 1, none below 0 (in either
    // order: the decomposition need not sort them).
    let shift = ((a + b - 1.0) / 2.0).max(0.0);
    let (s1, s2) = if a - shift < 0.0 {
        (0.0, b.min(1.0))
    } else if b - shift < 0.0 {
        (a.min(1.0), 0.0)
    } else {
        (a - shift, b - shift)
    };
    u * Matrix2::new(s1, 0.0, 0.0, s2) * v_t
}

/// The time and path grids of [`least_residual_in_order`], with the path's points on them.
struct OrderGrid {
    /// Time cells on `[0, end_s]` and their length (s).
    steps: usize,
    dt: f64,
    /// `r` at the path grid's points (spacing `dl`, s of path parameter) over `[0, L]`.
    points: Vec<Vector2<f64>>,
    dl: f64,
    /// Most cells a rounded law steps forward and back in one time cell.
    forward: usize,
    back: usize,
    /// ω (rad/s), `max |β|` (m/s), and the most length (m) of path a law travels: the path's
    /// own where laws only go forward, `max |β| · max(l̇_max, |l̇_min|) end_s` where they may
    /// go back.
    w: f64,
    beta_max: f64,
    travel: f64,
}

impl OrderGrid {
    fn new(
        path: &PlannedPath,
        (lo, hi): (f64, f64),
        end_s: f64,
        steps: usize,
        w: f64,
        beta_max: f64,
        length: f64,
    ) -> Option<Self> {
        let dt = end_s / steps as f64;
        let end = path.end();
        // dl ≥ hi·dt: a whole number of cells, as many as fit.
        let cells = ((end / (hi * dt)).floor() as usize).max(1);
        let dl = end / cells as f64;
        // dl ≥ hi·dt by construction, so a law moves at most one cell forward and
        // ⌈|lo|/hi⌉ back per time cell; the 1e-12 only keeps float noise on a whole ratio
        // (dl = hi·dt exactly) from counting a step that cannot happen.
        let forward = (hi * dt / dl - 1e-12).ceil().max(1.0) as usize;
        let back = if lo < 0.0 { (-lo * dt / dl - 1e-12).ceil().max(1.0) as usize } else { 0 };
        let travel = if lo < 0.0 { beta_max * hi.max(-lo) * end_s } else { length };
        let points = (0..=cells).map(|j| path.position(j as f64 * dl)).collect();
        (cells <= forward * steps).then_some(Self { steps, dt, points, dl, forward, back, w, beta_max, travel })
    }

    /// The least over the grid's paths (from the path's start at step 0 to its end at the
    /// last step) of `Σ_k W_k·(r_{k+1} − r_k)`, `W_k = A₁ cos ωt_k − A₂ sin ωt_k` at the
    /// middle of time cell `k`, less the slack; and that path's `M = [P Q]`, the direction
    /// in which the least rises fastest with `A`. The slack, for a law `l(t)` and its
    /// rounding (`|r(l(t_k)) − R_k| ≤ max|β| dl/2`, exact at both ends):
    /// - `∫ W·dr` over cell `k` is `W_k·Δr_k` to within `|W(t) − W_k| ≤ σ_max(A) ω dt/2`
    ///   times the length travelled in the cell, at most `travel` over all cells;
    /// - summed by parts, `Σ W_k·Δr_k − Σ W_k·ΔR_k` is at most `max|β| dl/2 · Σ|W_k − W_{k−1}|`.
    fn least(&self, a: &Matrix2<f64>) -> (f64, Matrix2<f64>) {
        self.search::<true>(a)
    }

    /// [`Self::least`]'s value alone: the scan reads no `M`, and carrying it along every
    /// point's best path made the bound about a quarter slower (2026-12-25; same values).
    fn least_value(&self, a: &Matrix2<f64>) -> f64 {
        self.search::<false>(a).0
    }

    /// The shortest-path search of [`Self::least`]; `M` (else 0) only `WITH_MOMENT`.
    fn search<const WITH_MOMENT: bool>(&self, a: &Matrix2<f64>) -> (f64, Matrix2<f64>) {
        let m = self.points.len() - 1;
        let mut cost = vec![f64::INFINITY; m + 1];
        let mut moment = vec![Matrix2::zeros(); m + 1];
        let (mut next, mut next_moment) = (cost.clone(), moment.clone());
        let mut projected = vec![0.0; m + 1];
        cost[0] = 0.0;
        let mut turns = 0.0;
        let mut last: Option<Vector2<f64>> = None;
        for k in 0..self.steps {
            let t = (k as f64 + 0.5) * self.dt;
            let (c, s) = ((self.w * t).cos(), (self.w * t).sin());
            let wk = a.column(0) * c - a.column(1) * s;
            if let Some(prev) = last {
                turns += (wk - prev).norm();
            }
            last = Some(wk);
            // Points reachable from the start by now and from which the end still is.
            let hi = ((k + 1) * self.forward).min(m);
            let lo = m.saturating_sub((self.steps - k - 1) * self.forward);
            next.fill(f64::INFINITY);
            // W_k·r at each point, so a step's cost is a difference of two of them.
            let first = lo.saturating_sub(self.forward);
            let last_point = (hi + self.back).min(m);
            for (p, r) in projected[first..=last_point].iter_mut().zip(&self.points[first..=last_point]) {
                *p = wk.dot(r);
            }
            for j in lo..=hi {
                let (mut v, mut from) = (f64::INFINITY, j);
                let froms = j.saturating_sub(self.forward)..=(j + self.back).min(m);
                for (i, (c_i, x_i)) in cost[froms.clone()].iter().zip(&projected[froms.clone()]).enumerate() {
                    let c_ij = c_i + projected[j] - x_i;
                    if c_ij < v {
                        (v, from) = (c_ij, froms.start() + i);
                    }
                }
                next[j] = v;
                if WITH_MOMENT && v.is_finite() {
                    let dr = self.points[j] - self.points[from];
                    next_moment[j] = moment[from] + Matrix2::from_columns(&[dr * c, -dr * s]);
                }
            }
            std::mem::swap(&mut cost, &mut next);
            std::mem::swap(&mut moment, &mut next_moment);
        }
        let sigma = a.svd(false, false).singular_values[0];
        let slack = 0.5 * sigma * self.w * self.dt * self.travel + 0.5 * self.beta_max * self.dl * turns;
        (cost[m] - slack, moment[m])
    }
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

    /// The projection onto the nuclear-norm ball lands inside it (the bound's validity rests
    /// on it): singular values of the result sum to at most 1, and a matrix inside stays.
    #[test]
    fn the_projection_stays_in_the_nuclear_ball() {
        for (a, b, c, d) in [(0.2, 0.0, 0.0, 1.5), (3.0, -1.0, 2.0, 0.5), (0.1, 0.2, -0.3, 0.1), (0.0, 2.0, 0.0, 0.0)] {
            let m = Matrix2::new(a, b, c, d);
            let p = onto_nuclear_ball(m);
            let s = p.svd(false, false).singular_values;
            assert!(s[0] + s[1] <= 1.0 + 1e-12, "{m} -> {p}");
            if m.svd(false, false).singular_values.sum() <= 1.0 {
                assert!((p - m).norm() < 1e-12, "{m} moved to {p}");
            }
        }
    }

    /// Two segments at a right angle, `len` each at `v`.
    fn corner(len: f64, v: f64) -> PlannedPath {
        let points = vec![Vector2::zeros(), Vector2::new(len, 0.0), Vector2::new(len, len)];
        PlannedPath::Polyline(Polyline::with_axis_speed(points, v).unwrap())
    }

    /// The residual amplitude (rad) of a forward law given as the times each segment of
    /// `corner(len, v)` moves at full speed, `[(start, end), ...]` per segment, in closed
    /// form: `U` per axis is `v ∫ e^{−iωt} dt` over its intervals, and the largest swing
    /// of the free oscillation is the largest `|n·U|` over directions `n` (scanned finely).
    fn corner_residual(v: f64, h: f64, moving: [&[(f64, f64)]; 2]) -> f64 {
        let w = (G / h).sqrt();
        let axis = |iv: &[(f64, f64)]| {
            iv.iter().fold((0.0, 0.0), |(re, im), &(a, b)| {
                // ∫ₐᵇ e^{−iωt} dt = (sin ωb − sin ωa)/ω − i (cos ωa − cos ωb)/ω
                (re + ((w * b).sin() - (w * a).sin()) / w, im - ((w * a).cos() - (w * b).cos()) / w)
            })
        };
        let (ux, uy) = (axis(moving[0]), axis(moving[1]));
        let most = (0..20000)
            .map(|k| {
                let a = std::f64::consts::PI * k as f64 / 20000.0;
                let (c, s) = (a.cos(), a.sin());
                (c * ux.0 + s * uy.0).hypot(c * ux.1 + s * uy.1)
            })
            .fold(0.0, f64::max);
        lag(h) * v * most / h
    }

    /// In order and with the end due at the plan's own end, the plan is the only law (one
    /// that went back could not make up for it at `l̇ ≤ 1`), so the bound is its own residual
    /// (closed form above) to within the grid's slack, forward-only or not.
    #[test]
    fn in_order_with_no_slack_the_bound_is_the_plans_own_residual() {
        for ldot in [(0.0, 1.0), (-1.0, 1.0)] {
            for (len, v, h) in [(0.2, 0.2, 2.0), (0.1, 0.25, 1.5)] {
                let path = corner(len, v);
                let p1 = len / v;
                let exact = corner_residual(v, h, [&[(0.0, p1)], &[(p1, 2.0 * p1)]]);
                let b = least_residual_in_order(&path, h, G, LOOP, ldot, path.end()).unwrap();
                assert!(b <= exact * 1.001 + 1e-9 && b >= 0.95 * exact, "{ldot:?} {len} {v} {h}: {b} vs {exact}");
            }
        }
    }

    /// Two perpendicular short segments of `P/2` each (`p1`, each shorter than half a
    /// period), forward laws:
    /// - the shaped law (each segment's halves half a period apart) ends at `T + P/2` and
    ///   leaves nothing, so the bound must be ~0 there;
    /// - by `E = 0.9 (T/2 + 3P/4)` the first segment's motion has at most `E − P/2` to
    ///   cancel in (the second needs its `P/2`), too little: along its own axis the least it can
    ///   leave is the relaxed bound of that segment alone by `E − P/2`. The bound in order
    ///   must find at least that, while the relaxed bound of the corner finds ~0, and it must
    ///   not exceed what a law that ends by `E` leaves.
    #[test]
    fn in_order_a_corner_keeps_its_first_segment_to_its_own_time() {
        let (len, v, h) = (0.15, 0.3, 2.0);
        let path = corner(len, v);
        let (p1, half) = (len / v, std::f64::consts::PI / (G / h).sqrt());
        assert!(p1 < half);
        let shaped = |gap: f64| {
            let s1: [(f64, f64); 2] = [(0.0, p1 / 2.0), (gap, gap + p1 / 2.0)];
            let o = gap + p1 / 2.0;
            let s2: [(f64, f64); 2] = [(o, o + p1 / 2.0), (o + gap, o + gap + p1 / 2.0)];
            (corner_residual(v, h, [&s1, &s2]), o + gap + p1 / 2.0)
        };
        let (left, end) = shaped(half);
        assert!(left < 1e-9, "{left}");
        let at_end = least_residual_in_order(&path, h, G, LOOP, (0.0, 1.0), end * 1.01).unwrap();
        let plan = least_residual_in_order(&path, h, G, LOOP, (0.0, 1.0), path.end()).unwrap();
        assert!(at_end < 0.01 * plan, "{at_end} vs the plan's {plan}");
        let short = 0.9 * (half + 1.5 * p1);
        let (squeezed, squeezed_end) = shaped((short - p1) / 2.0);
        assert!((squeezed_end - short).abs() < 1e-9);
        let first_alone = least_residual(&straight(len, v), h, G, LOOP, (0.0, 1.0), short - p1).unwrap();
        let b = least_residual_in_order(&path, h, G, LOOP, (0.0, 1.0), short).unwrap();
        let relaxed = least_residual(&path, h, G, LOOP, (0.0, 1.0), short).unwrap();
        assert!(
            b >= 0.95 * first_alone && b <= squeezed * 1.001,
            "bound {b}, first segment alone {first_alone}, a law {squeezed}"
        );
        assert!(first_alone > 0.2 * plan && relaxed < 0.01 * plan, "relaxed {relaxed}, plan {plan}");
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
