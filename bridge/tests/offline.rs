//! `craneswing offline` and `render` on the fixtures in testdata/: accuracy against truth,
//! the CSV contract, golden outputs, and every kind of bad input.
//! Golden files: `UPDATE_GOLDEN=1 cargo test -p craneswing-bridge --test offline` rewrites
//! `testdata/<seq>/expected_angles.csv` (after `bash testdata/regenerate.sh`).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

mod common;
use common::scratch;

fn craneswing(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_craneswing")).args(args).output().unwrap()
}

struct Run {
    out: Output,
    csv: String,
}

fn offline(dir: &Path, extra: &[&str]) -> Run {
    let out_dir = scratch(&format!("csv-{}", dir.file_name().unwrap().to_string_lossy()));
    let out_csv = out_dir.join("angles.csv");
    let mut args = vec!["offline", dir.to_str().unwrap(), "--out", out_csv.to_str().unwrap(), "--stats"];
    args.extend_from_slice(extra);
    let out = craneswing(&args);
    let csv = std::fs::read_to_string(&out_csv).unwrap_or_default();
    Run { out, csv }
}

fn stat(out: &Output, key: &str, field: &str) -> f64 {
    let text = String::from_utf8_lossy(&out.stdout);
    let line = text.lines().find(|l| l.starts_with(key)).unwrap_or_else(|| panic!("no `{key}` line in {text}"));
    let v = line.split_whitespace().find_map(|kv| kv.strip_prefix(&format!("{field}="))).unwrap();
    v.parse().unwrap()
}

fn rows(csv: &str) -> Vec<Vec<String>> {
    csv.lines().skip(1).map(|l| l.split(',').map(str::to_string).collect()).collect()
}

/// Accuracy bounds on each fixture (RMS over every measured angle, radians). Measured:
/// sweep 7.3e-5, swing 1.0e-4, hard 1.2e-4, mono16 (single view) 1.5e-4 (before issue 9:
/// 7.9e-5, 1.1e-4, 1.4e-4, 1.6e-4).
#[test]
fn fixtures_are_measured_within_their_bounds() {
    for (seq, rms_bound) in [("sweep", 1.5e-4), ("swing", 2e-4), ("hard", 2.5e-4), ("mono16", 3e-4)] {
        let r = offline(&root().join("testdata").join(seq), &[]);
        assert!(r.out.status.success(), "{seq}: {}", String::from_utf8_lossy(&r.out.stderr));
        let rms = stat(&r.out, "error_rad", "rms");
        assert!(rms <= rms_bound, "{seq}: RMS error {rms} > {rms_bound}");
        assert!(stat(&r.out, "latency_us", "n") > 0.0);
        assert!(r.csv.starts_with("t_ns,theta_x,theta_y,valid,"));
    }
}

#[test]
fn golden_angles_do_not_change() {
    let update = std::env::var_os("UPDATE_GOLDEN").is_some();
    for seq in ["sweep", "swing", "hard", "mono16"] {
        let dir = root().join("testdata").join(seq);
        let r = offline(&dir, &[]);
        // Compare t_ns, angles (to 1e-7 rad, above float noise across machines), valid, method.
        type Key = (String, Option<f64>, Option<f64>, String, String);
        let key = |csv: &str| -> Vec<Key> {
            rows(csv)
                .into_iter()
                .map(|f| (f[0].clone(), f[1].parse().ok(), f[2].parse().ok(), f[3].clone(), f[4].clone()))
                .collect()
        };
        let golden_path = dir.join("expected_angles.csv");
        if update {
            std::fs::write(&golden_path, &r.csv).unwrap();
            continue;
        }
        let golden = std::fs::read_to_string(&golden_path)
            .unwrap_or_else(|_| panic!("{} missing: run with UPDATE_GOLDEN=1", golden_path.display()));
        let (a, b) = (key(&r.csv), key(&golden));
        assert_eq!(a.len(), b.len(), "{seq}: row count");
        for (x, y) in a.iter().zip(&b) {
            assert_eq!((&x.0, &x.3, &x.4), (&y.0, &y.3, &y.4), "{seq}");
            for (p, q) in [(x.1, y.1), (x.2, y.2)] {
                match (p, q) {
                    (Some(p), Some(q)) => assert!((p - q).abs() < 1e-7, "{seq} t={}: {p} vs golden {q}", x.0),
                    (None, None) => {}
                    _ => panic!("{seq} t={}: presence differs", x.0),
                }
            }
        }
    }
}

#[test]
fn hidden_cable_frames_are_invalid_and_the_corrupt_frame_is_named() {
    let r = offline(&root().join("testdata/hard"), &[]);
    assert!(r.out.status.success());
    let err = String::from_utf8_lossy(&r.out.stderr);
    assert!(err.contains("cam_y/000007.png"), "{err}");
    // The cable is hidden for 1.20 ≤ t < 1.25 s: the x frames in there are not measured.
    let mut hidden_rows = 0;
    for f in rows(&r.csv) {
        let t: i64 = f[0].parse().unwrap();
        if (1_200_000_000..1_250_000_000).contains(&t) {
            hidden_rows += 1;
            assert_eq!(f[3], "0", "hidden row must be invalid: {f:?}");
            assert!(f[1].is_empty() && f[2].is_empty(), "no made-up angle: {f:?}");
        }
    }
    assert!(hidden_rows >= 2);
}

#[test]
fn single_camera_recording_leaves_the_other_column_empty() {
    let r = offline(&root().join("testdata/mono16"), &[]);
    assert!(r.out.status.success());
    for f in rows(&r.csv) {
        assert_eq!((f[3].as_str(), f[4].as_str()), ("1", "single_x"));
        assert!(!f[1].is_empty() && f[2].is_empty());
    }
}

#[test]
fn overlays_are_written_for_each_frame() {
    let o = scratch("overlay");
    let r = offline(&root().join("testdata/swing"), &["--overlay", o.to_str().unwrap()]);
    assert!(r.out.status.success());
    for cam in ["cam_x", "cam_y"] {
        let n = std::fs::read_dir(o.join(cam)).unwrap().count();
        assert_eq!(n, 30, "{cam}");
    }
    let png = std::fs::read(o.join("cam_x/000000.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
}

#[test]
fn colour_8_bit_recordings_measure_like_mono() {
    let rig = root().join("testdata/rig_small.toml");
    let mut csvs = Vec::new();
    for colour in [false, true] {
        let d = scratch(if colour { "colour" } else { "mono" });
        let mut args = vec![
            "render",
            "--rig",
            rig.to_str().unwrap(),
            "--out",
            d.to_str().unwrap(),
            "--scenario",
            "test1",
            "--from",
            "1.0",
            "--seconds",
            "0.1",
        ];
        if colour {
            args.push("--colour");
        }
        let out = craneswing(&args);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let r = offline(&d, &[]);
        assert!(r.out.status.success());
        csvs.push(rows(&r.csv));
    }
    assert_eq!(csvs[0].len(), 6);
    for (m, c) in csvs[0].iter().zip(&csvs[1]) {
        for i in [1, 2] {
            match (m[i].parse::<f64>(), c[i].parse::<f64>()) {
                (Ok(a), Ok(b)) => assert!((a - b).abs() < 2e-5, "mono {a} vs colour {b}"),
                (Err(_), Err(_)) => {}
                _ => panic!("{m:?} vs {c:?}"),
            }
        }
    }
}

fn copy_dir(src: &Path, dst: &Path) {
    std::fs::create_dir_all(dst).unwrap();
    for e in std::fs::read_dir(src).unwrap() {
        let e = e.unwrap();
        let p = e.path();
        if p.is_dir() {
            copy_dir(&p, &dst.join(e.file_name()));
        } else {
            std::fs::copy(&p, dst.join(e.file_name())).unwrap();
        }
    }
}

/// Each bad input stops with a message naming the file/field, or warns and goes on; never a panic.
#[test]
fn bad_inputs_give_clear_errors() {
    let base = root().join("testdata/swing");
    type Mutate = fn(&Path);
    let fatal: [(&str, Mutate, &str); 6] = [
        (
            "missing camera folder",
            |d| std::fs::remove_dir_all(d.join("cam_y")).unwrap(),
            "cam_y: camera folder is missing",
        ),
        ("bad header", |d| std::fs::write(d.join("cam_x/frames.csv"), "name,time\n").unwrap(), "frames.csv line 1"),
        (
            "non-integer time",
            |d| std::fs::write(d.join("cam_x/frames.csv"), "file,t_ns\n000000.png,12.5e3\n").unwrap(),
            "line 2",
        ),
        (
            "decreasing time",
            |d| std::fs::write(d.join("cam_x/frames.csv"), "file,t_ns\n000000.png,100\n000001.png,50\n").unwrap(),
            "timestamps must increase",
        ),
        (
            "bad rig field",
            |d| {
                let t =
                    std::fs::read_to_string(d.join("rig.toml")).unwrap().replacen("roi_top = 10", "roi_top = 100", 1);
                std::fs::write(d.join("rig.toml"), t).unwrap()
            },
            "camera.x.roi_top",
        ),
        ("unreadable rig", |d| std::fs::write(d.join("rig.toml"), "[camera.x\n").unwrap(), "rig"),
    ];
    for (name, mutate, needle) in fatal {
        let d = scratch("bad");
        copy_dir(&base, &d);
        mutate(&d);
        let r = offline(&d, &[]);
        let err = String::from_utf8_lossy(&r.out.stderr);
        assert_eq!(r.out.status.code(), Some(1), "{name}: {err}");
        assert!(err.contains(needle), "{name}: `{needle}` not in {err}");
        assert!(!err.contains("panicked"), "{name}");
    }
    // Recoverable: a truncated frame, a missing frame file and a frame of the wrong size.
    let d = scratch("recoverable");
    copy_dir(&base, &d);
    let f3 = d.join("cam_x/000003.png");
    let bytes = std::fs::read(&f3).unwrap();
    std::fs::write(&f3, &bytes[..bytes.len() / 3]).unwrap();
    std::fs::remove_file(d.join("cam_x/000005.png")).unwrap();
    image::GrayImage::new(64, 48).save(d.join("cam_x/000008.png")).unwrap();
    let r = offline(&d, &[]);
    let err = String::from_utf8_lossy(&r.out.stderr);
    assert!(r.out.status.success(), "{err}");
    for needle in ["000003.png", "000005.png", "000008.png: size 64×48"] {
        assert!(err.contains(needle), "`{needle}` not in {err}");
    }
    let rows = rows(&r.csv);
    assert_eq!(rows.len(), 30, "one row per frame, the bad ones included");
    for i in [3, 5, 8] {
        // Camera x failed; the row still carries camera y's angle alone.
        assert_eq!(rows[i][4], "single_y", "row {i}: {:?}", rows[i]);
        assert!(rows[i][1].is_empty());
    }
    // Not a folder at all.
    let out = craneswing(&["offline", "/nonexistent/folder"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent/folder"));
}
