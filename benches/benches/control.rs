//! Cost of one DRC step and one simulator step (1 ms of simulated time), and of what
//! drc-plus computes now and then: planning its time law, replanning it, identifying the
//! swing frequency.
//! Run: `cargo bench -p craneswing-benches --bench control`.

use craneswing_control::{Barrier, Drc, DrcConfig, FigureEight, PlannedPath, Plant, PlantModel, PlantParams, Polyline};
use criterion::{black_box, criterion_group, criterion_main, Criterion};
use nalgebra::Vector2;

fn drc_step(c: &mut Criterion) {
    let mut g = c.benchmark_group("drc_step");
    for (name, path) in [
        ("polyline", PlannedPath::Polyline(Polyline::test1())),
        ("figure8", PlannedPath::FigureEight(FigureEight::test2())),
    ] {
        let mut drc = Drc::new(DrcConfig::from_damping(1.0, 0.95, 9.81, 1e-4), 0.5);
        // Seeded, deterministic swing input: a slow Lissajous figure.
        let mut k = 0u64;
        g.bench_function(name, |b| {
            b.iter(|| {
                k = k.wrapping_add(1);
                let t = (k % 4000) as f64 * 1e-3;
                let theta = Vector2::new(0.01 * (3.2 * t).sin(), 0.008 * (2.9 * t).cos());
                let out = drc.step(1e-3, black_box(theta), &path);
                if out.l > path.end() {
                    drc = Drc::new(*drc.config(), 0.5);
                }
                out
            })
        });
    }
    g.finish();
}

fn plant_step(c: &mut Criterion) {
    let mut g = c.benchmark_group("plant_step_1ms");
    let barrier = Barrier {
        point: Vector2::new(0.0, 0.0),
        normal: Vector2::new(1.0, 0.0),
        z_top: -0.93,
        thickness: 0.05,
        stiffness: 200.0,
        damping: 8.0,
        friction: 4.0,
    };
    for (name, model, with_barrier) in [
        ("spherical_rk4", PlantModel::Spherical, false),
        ("spherical_rk4_barrier", PlantModel::Spherical, true),
        ("linear_rk4", PlantModel::Linear, false),
    ] {
        let fresh = || {
            let mut p = Plant::new(
                PlantParams { model, ..PlantParams::default() },
                Vector2::zeros(),
                Vector2::new(0.02, -0.01),
                Vector2::zeros(),
            );
            p.barrier = with_barrier.then_some(barrier);
            p
        };
        let mut plant = fresh();
        let mut k = 0u32;
        g.bench_function(name, |b| {
            b.iter(|| {
                // Restart every 5 s of simulated time: a swing left to decay for hours
                // reaches subnormal floats, which would time the FPU's slow path instead.
                k += 1;
                if k.is_multiple_of(5000) {
                    plant = fresh();
                }
                plant.step(1e-3, black_box(Vector2::new(0.01, 0.0)))
            })
        });
    }
    g.finish();
}

fn drc_plus_planning(c: &mut Criterion) {
    use craneswing_control::identify::FrequencyIdentifier;
    use craneswing_control::timelaw::{LawSettings, PlanStart, TimeLaw};
    let mut g = c.benchmark_group("drc_plus");
    g.sample_size(10);
    let s = LawSettings {
        cable_length: 0.95,
        g: 9.81,
        omega: 40.0,
        swing_weight: 0.1,
        vertex_dwell: 0.05,
        approach_speed: 0.5,
        deadline: None,
        robustness: 0.0,
        peak_target: None,
        sensor: None,
    };
    for (name, path) in
        [("test1", PlannedPath::Polyline(Polyline::test1())), ("test2", PlannedPath::FigureEight(FigureEight::test2()))]
    {
        g.bench_function(format!("plan_{name}"), |b| b.iter(|| TimeLaw::plan(black_box(&path), &s, 1e-3, 4.0)));
        // A replan a third of the way along, from a state 0.1° off the law's prediction.
        let law = TimeLaw::plan(&path, &s, 1e-3, 4.0);
        let nu = law.duration() / 3.0;
        let l = law.l_at(nu);
        let q = path.position(l);
        let start = PlanStart {
            l,
            theta: Vector2::new(0.1f64.to_radians(), 0.0),
            theta_dot: Vector2::zeros(),
            q,
            q_dot: Vector2::zeros(),
            r: q,
            hold: 0.0,
            elapsed: nu,
        };
        for (kind, quick) in [("quick", true), ("full", false)] {
            g.bench_function(format!("replan_{kind}_{name}"), |b| {
                b.iter(|| law.replan(&path, &s, 4.0, black_box(&start), nu, quick))
            });
        }
    }
    // 3 s of a seeded swing (60 Hz samples, 1 kHz inputs), then one estimate.
    let mut id = FrequencyIdentifier::new(9.81, 3.0);
    for k in 0..3000 {
        let t = k as f64 * 1e-3;
        id.input(t, 1e-3, Vector2::new(if t < 0.2 { 0.3 } else { 0.0 }, 0.0));
        if k % 17 == 0 {
            id.sample(t, Vector2::new(0.01 * (3.21 * t).sin(), 0.0));
        }
    }
    g.bench_function("identify_3s", |b| b.iter(|| black_box(&id).estimate(2.4, 4.2)));
    g.finish();
}

criterion_group!(benches, drc_step, plant_step, drc_plus_planning);
criterion_main!(benches);
