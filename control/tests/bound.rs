//! The least-residual bound (`craneswing_control::bound`) against the simulator: it comes
//! from the linear pendulum alone, so no simulated run of any controller, on the nonlinear
//! spherical plant with its sensor and inner loop, may leave less.

use craneswing_control::bound::least_residual_of;
use craneswing_control::random::random_case;
use craneswing_control::sweep::{COMPLETION_LIMIT, RESIDUAL_GOAL_RAD};
use craneswing_control::{simulate, Controller};

/// Random cases where the bound is far from zero: two segments each under cables of
/// 0.69–2.87 m; short moves (0.47–1.74 s of plan) and seed 304 (9.1 s). 143 and 157 are
/// short moves the bound is far from zero on only with the path taken in order
/// ([`craneswing_control::bound::least_residual_in_order`]).
const SHORT_CASES: [u64; 8] = [2, 4, 59, 105, 143, 157, 210, 304];

/// Every run of `off`, `drc` and `drc-plus` on the short cases leaves at least the bound at
/// its own completion time (2 % allowed for the cable's nonlinearity). Where the plan alone
/// runs, ending exactly on time, its law is the only one, so the bound is tight: within 5 %
/// of `off`'s residual. Measured: `off` 1.002–1.009× the bound, `drc` 1.4–12×.
#[test]
fn no_simulated_run_leaves_less_than_the_bound() {
    for seed in SHORT_CASES {
        let sc = random_case(seed).scenario;
        for c in [Controller::Off, Controller::Drc, Controller::DrcPlus] {
            let m = simulate(&sc, c).unwrap().metrics;
            let (tc, res) = (m.completion_s.unwrap(), m.residual_peak_rad.unwrap());
            let bound = least_residual_of(&sc, tc).unwrap();
            assert!(res >= 0.98 * bound, "seed {seed} {}: residual {res} below the bound {bound} at {tc} s", c.name());
            if c == Controller::Off {
                assert!(bound >= 0.95 * res, "seed {seed}: the bound {bound} is loose against the plan's {res}");
            }
        }
    }
}

/// The cases of the family on which the completion limit and the residual goal conflict:
/// seeds 4, 105 and 210 (0.47–0.64 s of plan under 1.2–1.9 m cables) by the relaxed bound
/// alone; 59, 143 and 157 (0.80–1.19 s of plan, 1.4–2.4 m) only with the path taken in
/// order (at 2× the plan: 0.66°, 0.51°, 1.36°; relaxed: 0). Seeds 70 and 2 leave room.
#[test]
fn the_bound_names_the_cases_where_no_law_meets_both_goals() {
    for (seed, conflict) in
        [(4, true), (105, true), (210, true), (59, true), (143, true), (157, true), (70, false), (2, false)]
    {
        let sc = random_case(seed).scenario;
        let bound = least_residual_of(&sc, COMPLETION_LIMIT * sc.plan_end()).unwrap();
        assert_eq!(bound > RESIDUAL_GOAL_RAD, conflict, "seed {seed}: {}°", bound.to_degrees());
    }
    // And no law at all ends before the plan does.
    let sc = random_case(4).scenario;
    assert_eq!(least_residual_of(&sc, 0.99 * sc.plan_end()), None);
}

/// The bound for the laws that never go back along the path
/// (`craneswing_control::bound::least_residual_forward_of`) against the simulator. The plan
/// alone is such a law, the only one that ends when it does, so it meets the bound to 5 %;
/// a drc-plus run whose reference never stepped back (one of these eight: its DRC correction
/// steps back on the others) is one too, and leaves no less (2 % allowed for the cable's
/// nonlinearity) at its own completion. On random-191 and 369 this
/// bound is above the goal at 2× the plan where the bound for all laws is not (0.41° and
/// 0.43° against 0 and 0.14°): a law that meets the goal in time there has to go back.
/// (The two bounds at 2× the plan are compared on those two seeds only, for the test's time.)
#[test]
fn no_forward_run_leaves_less_than_the_forward_bound() {
    use craneswing_control::bound::least_residual_forward_of;
    let mut forward_plus_runs = 0;
    for seed in [2, 4, 59, 105, 143, 157, 191, 369] {
        let sc = random_case(seed).scenario;
        for c in [Controller::Off, Controller::DrcPlus] {
            let run = simulate(&sc, c).unwrap();
            let forward = run.samples.windows(2).all(|w| w[1].l >= w[0].l - 1e-12);
            assert!(forward || c != Controller::Off, "seed {seed}: the plan alone stepped back");
            if !forward {
                continue;
            }
            forward_plus_runs += usize::from(c == Controller::DrcPlus);
            let m = run.metrics;
            let (tc, res) = (m.completion_s.unwrap(), m.residual_peak_rad.unwrap());
            let bound = least_residual_forward_of(&sc, tc).unwrap();
            assert!(res >= 0.98 * bound, "seed {seed} {}: residual {res} below the forward bound {bound}", c.name());
            if c == Controller::Off {
                assert!(
                    bound >= 0.95 * res,
                    "seed {seed}: the forward bound {bound} is loose against the plan's {res}"
                );
            }
        }
        // The two bounds at the limit are most of this test's time: compared where they differ.
        if seed == 191 || seed == 369 {
            let end = COMPLETION_LIMIT * sc.plan_end();
            let (all, forward) = (least_residual_of(&sc, end).unwrap(), least_residual_forward_of(&sc, end).unwrap());
            assert!(forward >= all - 1e-12, "seed {seed}: fewer laws, less left: {forward} < {all}");
            assert!(forward > RESIDUAL_GOAL_RAD && all <= RESIDUAL_GOAL_RAD, "seed {seed}: {forward} / {all}");
        }
    }
    assert!(forward_plus_runs >= 1, "no drc-plus run that never stepped back was checked");
}
