//! The `craneswing simulate` contract: JSON keys, files written, clear errors.

use std::path::PathBuf;
use std::process::Command;

fn craneswing() -> Command {
    Command::new(env!("CARGO_BIN_EXE_craneswing"))
}

mod common;
use common::scratch;

#[test]
fn json_prints_one_object_per_run_with_the_contract_keys() {
    let out =
        craneswing().args(["simulate", "--scenario", "test2", "--controller", "off,drc", "--json"]).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8(out.stdout).unwrap();
    let lines: Vec<_> = text.lines().collect();
    assert_eq!(lines.len(), 2);
    let keys = [
        "scenario",
        "controller",
        "max_swing_rad",
        "rms_swing_moving_rad",
        "residual_peak_rad",
        "completion_s",
        "path_dev_m",
        "tau_final_s",
    ];
    for (line, name) in lines.iter().zip(["off", "drc"]) {
        let v: serde_json::Value = serde_json::from_str(line).unwrap();
        let obj = v.as_object().unwrap();
        assert_eq!(obj.len(), keys.len());
        for k in keys {
            assert!(obj.contains_key(k), "missing {k}");
        }
        assert_eq!(obj["scenario"], "test2");
        assert_eq!(obj["controller"], name);
        assert!(obj["max_swing_rad"].as_f64().unwrap() > 0.0);
    }
}

#[test]
fn obstacle_run_reports_null_completion_for_drc() {
    let out = craneswing()
        .args(["simulate", "--scenario", "test1", "--obstacle", "--controller", "drc", "--json"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(v["completion_s"].is_null() && v["residual_peak_rad"].is_null());
}

#[test]
fn out_dir_gets_csv_metrics_and_plots() {
    let dir = scratch("out");
    let out = craneswing()
        .args(["simulate", "--scenario", "test1", "--controller", "off,drc", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    for f in [
        "test1_off.csv",
        "test1_drc.csv",
        "test1_metrics.jsonl",
        "test1_references.png",
        "test1_tau_l.png",
        "test1_swing.png",
        "test1_xy.png",
    ] {
        let p = dir.join(f);
        assert!(p.metadata().map(|m| m.len() > 100).unwrap_or(false), "{f} missing or empty");
    }
    let csv = std::fs::read_to_string(dir.join("test1_drc.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next().unwrap(),
        "t,theta_x,theta_y,theta_x_meas,theta_y_meas,tau,l,x_ref,y_ref,x,y,load_x,load_y,load_z,contact"
    );
    assert!(lines.count() > 3000, "one row per 1 ms step");
    let png = std::fs::read(dir.join("test1_swing.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_scenario_files_fail_with_a_message_naming_the_field() {
    let dir = scratch("bad");
    let cases = [
        ("neg.toml", "[path]\nkind = \"test1\"\n[plant]\ncable_length = -0.5\n", "plant.cable_length"),
        ("typo.toml", "[path]\nkind = \"test1\"\n[sensor]\nrate = 60\n", "rate"),
        ("syntax.toml", "[path\n", "line"),
    ];
    for (name, text, needle) in cases {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        let out = craneswing().args(["simulate", "--scenario"]).arg(&p).output().unwrap();
        assert_eq!(out.status.code(), Some(1), "{name}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(needle) && err.contains("error"), "{name}: {err}");
        assert!(!err.contains("panicked"));
    }
    let out = craneswing().args(["simulate", "--scenario", "nope.toml"]).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("nope.toml"));
    let out = craneswing().args(["simulate", "--controller", "pid"]).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("pid"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn shipped_scenario_files_run() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../testdata/scenarios");
    for f in ["example.toml", "lqr_corner.toml"] {
        let out = craneswing()
            .args(["simulate", "--controller", "drc", "--json", "--scenario"])
            .arg(root.join(f))
            .output()
            .unwrap();
        assert!(out.status.success(), "{f}: {}", String::from_utf8_lossy(&out.stderr));
    }
}

fn gst_rig(dir: &std::path::Path) -> PathBuf {
    let text =
        std::fs::read_to_string(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../testdata/rig_small.toml")).unwrap();
    let src = "gstreamer:videotestsrc num-buffers=20 ! video/x-raw,width=320,height=270,format=GRAY8,framerate=60/1 ! appsink";
    let p = dir.join("rig_gst.toml");
    std::fs::write(&p, text.replace("source = \"folder\"", &format!("source = \"{src}\""))).unwrap();
    p
}

/// `record` from GStreamer sources writes a recording folder `offline` can read.
#[test]
fn record_writes_a_recording_folder_from_live_sources() {
    let dir = scratch("record");
    let rig = gst_rig(&dir);
    let rec = dir.join("rec");
    let out =
        craneswing().args(["record", "--seconds", "5", "--rig"]).arg(&rig).arg("--out").arg(&rec).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    // Regression: the rig was re-serialised, and its provenance comments were lost.
    let copied = std::fs::read_to_string(rec.join("rig.toml")).unwrap();
    assert_eq!(copied, std::fs::read_to_string(&rig).unwrap());
    assert!(copied.starts_with("# The fixture rig"));
    for cam in ["cam_x", "cam_y"] {
        let idx = std::fs::read_to_string(rec.join(cam).join("frames.csv")).unwrap();
        let t: Vec<i64> = idx.lines().skip(1).map(|l| l.split(',').nth(1).unwrap().parse().unwrap()).collect();
        assert_eq!(t.len(), 20, "{cam}: all frames of the finite source");
        assert!(t.windows(2).all(|w| w[1] > w[0]));
    }
    // No cable in a test pattern: offline runs and marks every sample invalid.
    let out = craneswing().arg("offline").arg(&rec).args(["--out"]).arg(dir.join("a.csv")).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let csv = std::fs::read_to_string(dir.join("a.csv")).unwrap();
    assert!(csv.lines().skip(1).all(|l| l.split(',').nth(3) == Some("0")));
}

/// `live` against a robot that is not there: a clear error, a clean exit, no panic.
#[test]
fn live_with_no_robot_reports_it() {
    let dir = scratch("live");
    let rig = gst_rig(&dir);
    let out = craneswing()
        .args(["live", "--robot", "127.0.0.1:9", "--scenario", "test1", "--seconds", "3", "--rig"])
        .arg(&rig)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("never answered") && err.contains("127.0.0.1:9"), "{err}");
    let out = craneswing()
        .args(["live", "--robot", "127.0.0.1:9", "--scenario", "test1", "--rig"])
        .arg(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../testdata/rig_small.toml"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("folder"));
}

/// A scenario file for a loop run of about a second: 5 cm at 0.1 m/s, 0.5 s of residual
/// window, with `extra` TOML appended.
/// Returns the folder (removed when dropped) and the file in it.
fn short_scenario(name: &str, extra: &str) -> (common::Scratch, std::path::PathBuf) {
    let dir = scratch(name);
    let sc = dir.join("short.toml");
    let base = "residual_window = 0.5\n[path]\nkind = \"polyline\"\npoints = [[0, 0], [0.05, 0]]\naxis_speed = 0.1\n";
    std::fs::write(&sc, format!("{base}{extra}")).unwrap();
    (dir, sc)
}

/// `--show` opens the camera windows on a display (a virtual X server here) and draws
/// frames in them while the loop runs.
#[test]
fn show_draws_camera_windows_on_a_display() {
    let (_dir, sc) = short_scenario("show", "");
    let out = Command::new("xvfb-run")
        .args(["-a", "-s", "-screen 0 1024x768x24"])
        .arg(env!("CARGO_BIN_EXE_craneswing"))
        .args(["demo", "--controller", "drc", "--show", "--scenario"])
        .arg(&sc)
        .output()
        .expect("xvfb-run (installed by scripts/setup.sh)");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}\n{}", String::from_utf8_lossy(&out.stderr));
    let at = text.find(" shown").unwrap_or_else(|| panic!("no `N shown` in {text}"));
    let shown: u64 =
        text[..at].rsplit(' ').next().and_then(|n| n.parse().ok()).unwrap_or_else(|| panic!("bad count in {text}"));
    assert!(shown >= 10, "only {shown} frames drawn");
}

/// `demo` runs the rig's cable (robot-sim swings what the cameras film): a scenario with
/// another cable is run on the rig's, and the user is told, with both lengths.
#[test]
fn demo_warns_when_the_scenario_cable_is_not_the_rigs() {
    let (_dir, sc) = short_scenario("demo-cable", "[plant]\ncable_length = 1.6\n");
    let out = craneswing().args(["demo", "--controller", "off", "--scenario"]).arg(&sc).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("has a 1.600 m cable, but the rig films a 0.950 m one"), "{err}");
}

/// `simulate --verbose` logs each drc-plus replan with what the new law leaves and what the
/// law it replaced would have left; without `--verbose` the routine replans stay quiet.
/// Told test1's cable is 1.14 m, the adoption's replan leaves 0.18° where the law for
/// 1.14 m would have left 0.70°.
#[test]
fn simulate_verbose_logs_what_each_replan_leaves() {
    let dir = scratch("replan-log");
    let sc = dir.join("told-wrong.toml");
    std::fs::write(&sc, "[path]\nkind = \"test1\"\n[controller]\ncable_length = 1.14\n").unwrap();
    let run = |verbose: bool| {
        let mut cmd = craneswing();
        cmd.args(["simulate", "--controller", "drc-plus", "--scenario"]).arg(&sc);
        if verbose {
            cmd.arg("--verbose");
        }
        let out = cmd.output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr).into_owned();
        assert!(out.status.success(), "{err}");
        err
    };
    let err = run(true);
    let line = err.lines().find(|l| l.contains("drc-plus: replanned at t = ")).unwrap_or_else(|| panic!("{err}"));
    assert!(line.contains("in the believed model; the law in force would have left"), "{line}");
    assert!(!run(false).contains("replanned at"));
}

/// The robustness study writes one CSV row per run, the Markdown tables and a plot per
/// scenario and parameter; drc-plus keeps its path deviation at or below `off`'s throughout.
#[test]
fn sweep_writes_the_study() {
    let dir = scratch("sweep");
    let out = craneswing()
        .args(["simulate", "--sweep", "--random-from", "1", "--random-cases", "2", "--noise-seed", "3", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let csv = std::fs::read_to_string(dir.join("sweep.csv")).unwrap();
    let rows: Vec<Vec<&str>> = csv.lines().skip(1).map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 2 * 14 * 6);
    for sc in ["test1", "test2"] {
        for p in ["cable_length_error", "latency_frames", "noise_rad", "mass_ratio"] {
            assert!(dir.join(format!("sweep_{sc}_{p}.png")).exists());
            let of = |c: &str| {
                rows.iter()
                    .filter(|r| r[0] == sc && r[1] == p && r[3] == c)
                    .map(|r| r[8].parse::<f64>().unwrap())
                    .collect::<Vec<_>>()
            };
            for (plus, off) in of("drc-plus").iter().zip(of("off")) {
                assert!(*plus <= off + 2e-5, "{sc} {p}: drc-plus path dev {plus} > off {off}");
            }
        }
    }
    assert!(std::fs::read_to_string(dir.join("sweep.md")).unwrap().contains("## test2: mass_ratio"));
    // The random-path study: one row per case and controller, its table and its plot.
    let md = std::fs::read_to_string(dir.join("sweep.md")).unwrap();
    assert!(md.contains("## Random paths (2 seeded cases)") && md.contains("Seeds 1–2;"), "{md}");
    assert!(md.contains("drawn with `--noise-seed 3`"), "{md}");
    let random = std::fs::read_to_string(dir.join("random.csv")).unwrap();
    assert_eq!(random.lines().count(), 1 + 2 * 3, "{random}");
    assert!(
        random.lines().next().is_some_and(|h| h
            .ends_with(",replan_delay_s,noise_seed,least_residual_by_limit_rad,least_residual_forward_by_limit_rad")),
        "{random}"
    );
    assert!(random.lines().skip(1).all(|l| l.split(',').nth(15) == Some("3")), "{random}");
    assert!(md.contains("No law on the path, whatever the controller"), "{md}");
    assert!(md.contains("forward along the path (as drc-plus plans them"), "{md}");
    assert!(dir.join("sweep_random.png").exists());
    // A case runs again on its own by its seed and noise seed, with the numbers of its row.
    let row: Vec<&str> =
        random.lines().find(|l| l.starts_with("1,") && l.contains(",drc-plus,")).unwrap().split(',').collect();
    let out = craneswing()
        .args(["simulate", "--scenario", "random-1", "--controller", "drc-plus", "--noise-seed", "3", "--json"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["scenario"], "random-1");
    for (key, col) in [("max_swing_rad", 9), ("residual_peak_rad", 10), ("completion_s", 11)] {
        let (run, sweep) = (v[key].as_f64().unwrap(), row[col].parse::<f64>().unwrap());
        assert!((run - sweep).abs() <= 1e-6 * sweep.abs(), "{key}: {run} alone, {sweep} in the sweep");
    }
}

/// `--replan-delay` puts drc-plus's replans in force late, as the live loop's planner thread
/// does: on `random-73` the law its identification leads to begins with a dwell, and with the
/// replan 25 ms late the run must differ from the one in place and still keep the law (plain
/// DRC leaves 8.4° there). A delay the loop cannot mean is refused.
#[test]
fn replan_delay_runs_drc_plus_replans_late_and_refuses_a_delay_it_cannot_mean() {
    let run = |extra: &[&str]| {
        let out = craneswing()
            .args(["simulate", "--scenario", "random-73", "--controller", "drc-plus", "--json"])
            .args(extra)
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        v["residual_peak_rad"].as_f64().unwrap().to_degrees()
    };
    let (here, late) = (run(&[]), run(&["--replan-delay", "0.025"]));
    assert!(here != late, "the delay changed nothing: {here}°");
    assert!(late < 1.0, "late {late:.3}° (in place {here:.3}°)");
    for bad in ["0", "-0.01", "1.5", "NaN", "inf"] {
        let out = craneswing().args(["simulate", "--scenario", "test1", "--replan-delay", bad]).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success() && err.contains("--replan-delay"), "{bad}: {err}");
    }
}
