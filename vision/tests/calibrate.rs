//! Calibration against truth from outside the code under test.
//!
//! - Intrinsics: chessboard views rendered by inverse mapping every pixel through
//!   OpenCV's own distortion model (`undistortPoints`, iterated to 1e-10 px), then
//!   intersecting its ray with the board plane; anti-aliased by a box filter of each
//!   pixel's footprint on the board. Our `CameraModel` is not used to make them.
//! - Import: hand-written OpenCV FileStorage (YAML, XML) and ROS camera_info files.
//! - Zero and length: the project's renderer, with the true mounting and cable, measured
//!   with the rig the user believes.

use craneswing_vision::calibrate::import::import_intrinsics_str;
use craneswing_vision::calibrate::intrinsics::{calibrate_images, list_images, Board};
use craneswing_vision::calibrate::length::length_from_recording;
use craneswing_vision::calibrate::provenance::{rig_toml_with_provenance, Provenance};
use craneswing_vision::calibrate::zero::{tilt, zero_recordings};
use craneswing_vision::calibrate::{apply_intrinsics, intrinsics_fields, Intrinsics};
use craneswing_vision::offline::{process_recording, truth_errors, OfflineOptions};
use craneswing_vision::render::RenderParams;
use craneswing_vision::synth::{write_recording, SynthOptions, Trajectory};
use craneswing_vision::{Axis, Rig, VisionError};
use nalgebra::{Point3, Rotation3, Vector2, Vector3};
use opencv::calib3d;
use opencv::core::{self, Mat, Point2d, Point3d, TermCriteria, Vector};
use opencv::prelude::*;
use rand::{Rng, SeedableRng};
use std::path::{Path, PathBuf};

// The bridge's scratch folders (removed when the test passes), shared rather than copied.
#[path = "../../bridge/tests/common/mod.rs"]
mod common;
use common::scratch;

fn testdata(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../testdata").join(name)
}

// ---------------------------------------------------------------------------------------
// Chessboard views through OpenCV's model.

/// The camera the views are rendered with (OpenCV's meaning of every number).
#[derive(Clone, Copy)]
struct Truth {
    fx: f64,
    fy: f64,
    cx: f64,
    cy: f64,
    dist: [f64; 5],
    width: usize,
    height: usize,
}

const TRUTH: Truth = Truth {
    fx: 820.0,
    fy: 812.0,
    cx: 331.5,
    cy: 236.2,
    dist: [-0.21, 0.085, 0.0007, -0.0005, 0.0],
    width: 640,
    height: 480,
};

fn k_mat(t: &Truth) -> Mat {
    Mat::from_slice_2d(&[[t.fx, 0.0, t.cx], [0.0, t.fy, t.cy], [0.0, 0.0, 1.0]]).unwrap()
}

fn d_mat(t: &Truth) -> Mat {
    Mat::from_slice(&t.dist).unwrap().try_clone().unwrap()
}

/// Undistorted normalised coordinates of every pixel centre, by OpenCV.
fn normalised_map(t: &Truth) -> Vec<(f64, f64)> {
    let pts: Vec<Point2d> =
        (0..t.height).flat_map(|v| (0..t.width).map(move |u| Point2d::new(u as f64, v as f64))).collect();
    let src = Mat::from_slice(&pts).unwrap().try_clone().unwrap();
    let mut dst = Mat::default();
    let crit = TermCriteria::new(core::TermCriteria_COUNT + core::TermCriteria_EPS, 500, 1e-10).unwrap();
    calib3d::undistort_points_iter(&src, &mut dst, &k_mat(t), &d_mat(t), &core::no_array(), &core::no_array(), crit)
        .unwrap();
    dst.data_typed::<Point2d>().unwrap().iter().map(|p| (p.x, p.y)).collect()
}

/// OpenCV's projection of board points (board frame) for a pose.
fn project(t: &Truth, rvec: &Vector3<f64>, tvec: &Vector3<f64>, pts: &[[f64; 3]]) -> Vec<(f64, f64)> {
    let obj: Vector<Point3d> = pts.iter().map(|p| Point3d::new(p[0], p[1], p[2])).collect();
    let r = Mat::from_slice(rvec.as_slice()).unwrap().try_clone().unwrap();
    let tv = Mat::from_slice(tvec.as_slice()).unwrap().try_clone().unwrap();
    let mut out = Vector::<Point2d>::new();
    calib3d::project_points_def(&obj, &r, &tv, &k_mat(t), &d_mat(t), &mut out).unwrap();
    out.iter().map(|p| (p.x, p.y)).collect()
}

/// Box-filtered ±1 square wave of period 2·sq (+1 on even squares), footprint `e`.
fn square_wave(x: f64, sq: f64, e: f64) -> f64 {
    let m = x / sq;
    let k = m.floor();
    let s = if (k as i64).rem_euclid(2) == 0 { 1.0 } else { -1.0 };
    let frac = m - k;
    s * (2.0 * frac.min(1.0 - frac) * sq / e).min(1.0)
}

/// Box-filtered indicator of [lo, hi].
fn inside(x: f64, lo: f64, hi: f64, e: f64) -> f64 {
    ((x - lo) / e + 0.5).clamp(0.0, 1.0) * ((hi - x) / e + 0.5).clamp(0.0, 1.0)
}

/// Render a view: checker of (cols+1)×(rows+1) squares on white paper one square wider,
/// on a grey background. Inner corner (i, j) is at board ((i+1)·sq, (j+1)·sq).
fn render_board(
    t: &Truth,
    map: &[(f64, f64)],
    board: &Board,
    rvec: &Vector3<f64>,
    tvec: &Vector3<f64>,
    seed: u64,
) -> Vec<u8> {
    let (w, h) = (t.width, t.height);
    let r = Rotation3::from_scaled_axis(*rvec).into_inner();
    let rt = r.transpose() * tvec;
    let xy: Vec<Option<(f64, f64)>> = map
        .iter()
        .map(|(x, y)| {
            let rd = r.transpose() * Vector3::new(*x, *y, 1.0);
            let s = rt.z / rd.z;
            (s > 0.0).then(|| (s * rd.x - rt.x, s * rd.y - rt.y))
        })
        .collect();
    let sq = board.square_m;
    let (bw, bh) = ((board.cols + 1) as f64 * sq, (board.rows + 1) as f64 * sq);
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let noise = rand_distr::Normal::new(0.0, 1.5).unwrap();
    let mut out = vec![0u8; w * h];
    for v in 0..h {
        for u in 0..w {
            let Some((x, y)) = xy[v * w + u] else {
                out[v * w + u] = 80;
                continue;
            };
            // The pixel's footprint on the board from its neighbours.
            let at = |uu: usize, vv: usize| xy[vv * w + uu].unwrap_or((x, y));
            let (ul, ur) = (at(u.saturating_sub(1), v), at((u + 1).min(w - 1), v));
            let (vu, vd) = (at(u, v.saturating_sub(1)), at(u, (v + 1).min(h - 1)));
            let (du, dv) = ((ur.0 - ul.0, ur.1 - ul.1), (vd.0 - vu.0, vd.1 - vu.1));
            let (nu, nv) =
                (((u + 1).min(w - 1) - u.saturating_sub(1)) as f64, ((v + 1).min(h - 1) - v.saturating_sub(1)) as f64);
            let ex = ((du.0 / nu).abs() + (dv.0 / nv).abs()).max(1e-9);
            let ey = ((du.1 / nu).abs() + (dv.1 / nv).abs()).max(1e-9);
            let c = square_wave(x, sq, ex) * square_wave(y, sq, ey);
            let wc = inside(x, 0.0, bw, ex) * inside(y, 0.0, bh, ey);
            let wp = inside(x, -sq, bw + sq, ex) * inside(y, -sq, bh + sq, ey);
            let paper = wc * (128.0 - 100.0 * c) + (1.0 - wc) * 228.0;
            let g = wp * paper + (1.0 - wp) * 80.0 + rng.sample(noise);
            out[v * w + u] = g.round().clamp(0.0, 255.0) as u8;
        }
    }
    out
}

/// Random poses that keep the whole paper in view, the board seen at 15–40° tilts over
/// the whole image (`spread` 1) or all near the centre and far away (`spread` 0).
fn poses(
    t: &Truth,
    map: &[(f64, f64)],
    board: &Board,
    n: usize,
    spread: f64,
    seed: u64,
) -> Vec<(Vector3<f64>, Vector3<f64>)> {
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let sq = board.square_m;
    let (bw, bh) = ((board.cols + 1) as f64 * sq, (board.rows + 1) as f64 * sq);
    let paper = [
        [-sq, -sq, 0.0],
        [bw + sq, -sq, 0.0],
        [-sq, bh + sq, 0.0],
        [bw + sq, bh + sq, 0.0],
        [bw / 2.0, -sq, 0.0],
        [bw / 2.0, bh + sq, 0.0],
        [-sq, bh / 2.0, 0.0],
        [bw + sq, bh / 2.0, 0.0],
    ];
    let mut out = Vec::new();
    while out.len() < n {
        let (u0, v0) = if spread > 0.0 {
            (rng.random_range(0.12..0.88) * t.width as f64, rng.random_range(0.12..0.88) * t.height as f64)
        } else {
            (rng.random_range(0.45..0.55) * t.width as f64, rng.random_range(0.45..0.55) * t.height as f64)
        };
        let (x0, y0) = map[(v0 as usize) * t.width + u0 as usize];
        let z = if spread > 0.0 { rng.random_range(0.33..0.65) } else { rng.random_range(0.95..1.1) };
        let sign = |r: &mut rand::rngs::StdRng| if r.random_bool(0.5) { 1.0 } else { -1.0 };
        let tilt_a = sign(&mut rng) * rng.random_range(15.0f64..40.0).to_radians();
        let tilt_b = rng.random_range(-25.0f64..25.0).to_radians();
        let spin = rng.random_range(-30.0f64..30.0).to_radians();
        let (tx, ty) = if rng.random_bool(0.5) { (tilt_a, tilt_b) } else { (tilt_b, tilt_a) };
        let r = Rotation3::from_axis_angle(&Vector3::z_axis(), spin)
            * Rotation3::from_axis_angle(&Vector3::x_axis(), tx)
            * Rotation3::from_axis_angle(&Vector3::y_axis(), ty);
        let centre = Vector3::new(x0, y0, 1.0) * z;
        let tvec = centre - r * Vector3::new(bw / 2.0, bh / 2.0, 0.0);
        let rvec = r.scaled_axis();
        let px = project(t, &rvec, &tvec, &paper);
        let m = 4.0;
        if px.iter().all(|(u, v)| *u > m && *v > m && *u < t.width as f64 - m && *v < t.height as f64 - m) {
            out.push((rvec, tvec));
        }
    }
    out
}

fn write_png(path: &Path, data: &[u8], w: usize, h: usize) {
    image::GrayImage::from_raw(w as u32, h as u32, data.to_vec()).unwrap().save(path).unwrap();
}

const BOARD: Board = Board { cols: 9, rows: 6, square_m: 0.02 };

/// The issue's bounds: fx, fy within 0.3 %, cx, cy within 2 px, RMS ≤ 0.3 px. Then the
/// intrinsics written into a rig and read back by our `CameraModel` project the board
/// where OpenCV does (a convention error between the rig and OpenCV would fail here).
#[test]
fn intrinsics_are_recovered_from_views_rendered_through_opencvs_model() {
    let t = TRUTH;
    let map = normalised_map(&t);
    let dir = scratch("boards");
    let views = poses(&t, &map, &BOARD, 14, 1.0, 11);
    for (k, (r, tv)) in views.iter().enumerate() {
        write_png(
            &dir.join(format!("view{k:02}.png")),
            &render_board(&t, &map, &BOARD, r, tv, k as u64),
            t.width,
            t.height,
        );
    }
    // An image without a board is skipped with a warning naming it.
    let blank: Vec<u8> = (0..t.width * t.height).map(|i| (100 + (i * 7919) % 23) as u8).collect();
    write_png(&dir.join("zz_blank.png"), &blank, t.width, t.height);
    let images = list_images(&dir).unwrap();
    let mut calls = 0;
    let rep = calibrate_images(&images, &BOARD, &mut |_, _| calls += 1).unwrap();
    let k = rep.intrinsics;
    eprintln!("{}", rep.summary_line());
    eprintln!(
        "errors: fx {:+.4} %, fy {:+.4} %, cx {:+.3} px, cy {:+.3} px; coverage {:.2}; warnings {:?}",
        100.0 * (k.fx / t.fx - 1.0),
        100.0 * (k.fy / t.fy - 1.0),
        k.cx - t.cx,
        k.cy - t.cy,
        rep.coverage,
        rep.warnings
    );
    assert_eq!(calls, 15);
    assert_eq!((rep.views_used, rep.views_total), (14, 15));
    assert_eq!(rep.skipped.len(), 1);
    assert!(rep.skipped[0].0.ends_with("zz_blank.png"), "{:?}", rep.skipped);
    assert!((k.fx / t.fx - 1.0).abs() < 0.003 && (k.fy / t.fy - 1.0).abs() < 0.003, "{k:?}");
    assert!((k.cx - t.cx).abs() < 2.0 && (k.cy - t.cy).abs() < 2.0, "{k:?}");
    assert!(rep.rms_px <= 0.3, "rms {}", rep.rms_px);
    assert!(rep.warnings.is_empty(), "{:?}", rep.warnings);

    // Into a rig (640×480 camera x), through its text, back into our camera model.
    let mut rig = Rig::load(&testdata("rig_default.toml")).unwrap();
    apply_intrinsics(&mut rig, Axis::X, &k).unwrap();
    let step = Provenance::now("calibrate intrinsics", intrinsics_fields(Axis::X), "test", "test");
    let rig = Rig::from_toml_str(&rig_toml_with_provenance(&rig, None, &step), "written").unwrap();
    let mut cam = rig.camera_x.unwrap().model;
    let corners: Vec<[f64; 3]> = BOARD.object_points().iter().map(|p| [p[0] + 0.02, p[1] + 0.02, 0.0]).collect();
    let mut worst: f64 = 0.0;
    for (r, tv) in &views {
        cam.camera_from_world = Rotation3::from_scaled_axis(*r).into_inner();
        cam.translation = *tv;
        for (p, (u, v)) in corners.iter().zip(project(&t, r, tv, &corners)) {
            let q = cam.project(&Point3::new(p[0], p[1], p[2])).unwrap();
            worst = worst.max((q.x - u).hypot(q.y - v));
        }
    }
    eprintln!("rig model against OpenCV's true projection: worst {worst:.3} px");
    assert!(worst < 0.5, "worst {worst} px");
}

/// Fewer than 5 views is an error; views bunched in the centre warn about coverage.
#[test]
fn too_few_views_fail_and_bunched_views_warn() {
    let t = TRUTH;
    let map = normalised_map(&t);
    let dir = scratch("few");
    for (k, (r, tv)) in poses(&t, &map, &BOARD, 4, 1.0, 3).iter().enumerate() {
        write_png(&dir.join(format!("v{k}.png")), &render_board(&t, &map, &BOARD, r, tv, k as u64), t.width, t.height);
    }
    match calibrate_images(&list_images(&dir).unwrap(), &BOARD, &mut |_, _| {}) {
        Err(VisionError::TooFewViews { used: 4, total: 4, needed: 5 }) => {}
        other => panic!("{other:?}"),
    }
    let dir = scratch("bunched");
    for (k, (r, tv)) in poses(&t, &map, &BOARD, 6, 0.0, 4).iter().enumerate() {
        write_png(&dir.join(format!("v{k}.png")), &render_board(&t, &map, &BOARD, r, tv, k as u64), t.width, t.height);
    }
    let rep = calibrate_images(&list_images(&dir).unwrap(), &BOARD, &mut |_, _| {}).unwrap();
    assert!(rep.coverage < 0.6, "{}", rep.coverage);
    assert!(rep.warnings.iter().any(|w| w.contains("cover")), "{:?}", rep.warnings);
    assert!(
        Board::parse("9x9", 0.02).is_err() && Board::parse("9-6", 0.02).is_err() && Board::parse("9x6", 0.0).is_err()
    );
}

// ---------------------------------------------------------------------------------------
// Import.

const OPENCV_YAML: &str = "%YAML:1.0
---
calibration_time: \"Mon Dec 14 21:00:00 2026\"
image_width: 640
image_height: 480
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 8.2012e+02, 0., 3.2155e+02, 0., 8.1877e+02, 2.3911e+02, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 5
   cols: 1
   dt: d
   data: [ -2.1e-01, 8.5e-02, 7.0e-04, -5.0e-04, 1.2e-02 ]
avg_reprojection_error: 0.21
";

const OPENCV_XML: &str = r#"<?xml version="1.0"?>
<opencv_storage>
<image_width>640</image_width>
<image_height>480</image_height>
<camera_matrix type_id="opencv-matrix">
  <rows>3</rows>
  <cols>3</cols>
  <dt>d</dt>
  <data>
    820.12 0. 321.55 0. 818.77 239.11 0. 0. 1.</data></camera_matrix>
<distortion_coefficients type_id="opencv-matrix">
  <rows>1</rows>
  <cols>5</cols>
  <dt>d</dt>
  <data>
    -0.21 0.085 0.0007 -0.0005 0.012</data></distortion_coefficients>
</opencv_storage>
"#;

const ROS_YAML: &str = "image_width: 640
image_height: 480
camera_name: narrow_stereo
camera_matrix:
  rows: 3
  cols: 3
  data: [820.12, 0, 321.55, 0, 818.77, 239.11, 0, 0, 1]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [-0.21, 0.085, 0.0007, -0.0005, 0.012]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]
projection_matrix:
  rows: 3
  cols: 4
  data: [800, 0, 321, 0, 0, 800, 239, 0, 0, 0, 1, 0]
";

#[test]
fn imports_opencv_yaml_xml_and_ros_camera_info() {
    let want = Intrinsics {
        fx: 820.12,
        fy: 818.77,
        cx: 321.55,
        cy: 239.11,
        dist: [-0.21, 0.085, 0.0007, -0.0005, 0.012],
        width: Some(640),
        height: Some(480),
    };
    for (text, name) in [(OPENCV_YAML, "cam.yaml"), (OPENCV_XML, "cam.xml"), (ROS_YAML, "ost.yaml")] {
        let k = import_intrinsics_str(text, Path::new(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(k, want, "{name}");
    }
    // Into a 640×480 rig camera; a 1280×960 calibration does not fit it.
    let mut rig = Rig::load(&testdata("rig_default.toml")).unwrap();
    apply_intrinsics(&mut rig, Axis::Y, &want).unwrap();
    assert_eq!(rig.camera_y.as_ref().unwrap().model.fx, 820.12);
    let big = ROS_YAML.replace("width: 640", "width: 1280").replace("height: 480", "height: 960");
    let k = import_intrinsics_str(&big, Path::new("big.yaml")).unwrap();
    match apply_intrinsics(&mut rig, Axis::X, &k) {
        Err(VisionError::RigField { field, message, .. }) => {
            assert_eq!(field, "camera.x.width");
            assert!(message.contains("1280×960") && message.contains("640×480"), "{message}");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn other_distortion_models_are_refused_with_their_name() {
    let fisheye = ROS_YAML.replace("plumb_bob", "equidistant");
    match import_intrinsics_str(&fisheye, Path::new("fish.yaml")) {
        Err(e @ VisionError::UnsupportedModel { .. }) => assert!(e.to_string().contains("`equidistant`"), "{e}"),
        other => panic!("{other:?}"),
    }
    let rational = OPENCV_YAML.replace("rows: 5", "rows: 8").replace("1.2e-02 ]", "1.2e-02, 0.3, 0.01, 0.002 ]");
    match import_intrinsics_str(&rational, Path::new("rat.yaml")) {
        Err(e @ VisionError::UnsupportedModel { .. }) => assert!(e.to_string().contains("rational_polynomial"), "{e}"),
        other => panic!("{other:?}"),
    }
    // Malformed files name what is wrong.
    let no_k = ROS_YAML.replace("camera_matrix:", "camera_matrx:");
    let e = import_intrinsics_str(&no_k, Path::new("nok.yaml")).unwrap_err().to_string();
    assert!(e.contains("camera_matrix"), "{e}");
    let skew = ROS_YAML.replace("[820.12, 0, 321.55", "[820.12, 3.5, 321.55");
    let e = import_intrinsics_str(&skew, Path::new("skew.yaml")).unwrap_err().to_string();
    assert!(e.contains("skew"), "{e}");
    assert!(import_intrinsics_str("<<<not a file", Path::new("junk.yaml")).is_err());
}

// ---------------------------------------------------------------------------------------
// Zero: a rig mounted off what its file says.

/// The believed rig (the fixtures' 320×270 cameras), and the true one: camera x rolled
/// 1.5° and pitched 1°, camera y rolled −1° and pitched 1.5°, about their centres.
fn mounted_off(believed: &Rig) -> (Rig, [(f64, f64); 2]) {
    let tilts = [(1.5f64.to_radians(), 1.0f64.to_radians()), ((-1.0f64).to_radians(), 1.5f64.to_radians())];
    let mut truth = believed.clone();
    for (cam, (roll, pitch)) in
        [truth.camera_x.as_mut().unwrap(), truth.camera_y.as_mut().unwrap()].into_iter().zip(tilts)
    {
        let q = tilt(cam, roll, pitch);
        let centre = cam.model.centre_in_world();
        cam.model.camera_from_world *= q.transpose();
        cam.model.translation = -(cam.model.camera_from_world * centre.coords);
    }
    (truth, tilts)
}

/// The load at rest (θ = 0) at each platform position for `hold` frames (60 Hz).
fn rest_trajectory(positions: &[(f64, f64)], hold: usize) -> Trajectory {
    let hold_s = hold as f64 / 60.0;
    let mut samples = Vec::new();
    for (k, (x, y)) in positions.iter().enumerate() {
        for j in 0..(hold_s * 1000.0) as usize {
            samples.push((k as f64 * hold_s + j as f64 * 1e-3, Vector2::new(*x, *y), Vector2::zeros()));
        }
    }
    Trajectory { samples }
}

/// Film `traj` with the true rig, and leave the believed rig in the folder.
fn film(dir: &Path, truth: &Rig, believed: &Rig, traj: &Trajectory, seconds: f64, seed: u64) {
    let opts = SynthOptions { seconds, y_offset_s: 0.0, start_s: 0.25 / 60.0, seed, ..SynthOptions::default() };
    write_recording(dir, truth, traj, &opts, &mut |_, _| {}).unwrap();
    std::fs::write(dir.join("rig.toml"), believed.to_toml()).unwrap();
}

/// Random static poses (θ within ±0.12 rad) at random platform positions, one 60 Hz frame
/// each, both cameras synchronised.
fn random_poses(n: usize, seed: u64) -> Trajectory {
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let mut samples = Vec::new();
    for k in 0..n {
        let q = Vector2::new(rng.random_range(-0.12..0.12), rng.random_range(-0.12..0.12));
        let th = Vector2::new(rng.random_range(-0.12..0.12), rng.random_range(-0.12..0.12));
        for j in 0..17 {
            samples.push((k as f64 / 60.0 + j as f64 * 1e-3, q, th));
        }
    }
    Trajectory { samples }
}

fn rms_error(dir: &Path, rig: &Rig) -> f64 {
    let rep = process_recording(dir, rig, &OfflineOptions::default(), &mut |_, _| {}).unwrap();
    truth_errors(&rep).unwrap().0
}

/// The issue's bound: after `zero`, random static poses measured with ≤ 3e-4 rad RMS error
/// (against ~1e-2 with the rig as believed); roll and pitch found within 0.02°.
#[test]
fn zero_corrects_a_rig_mounted_off_by_a_degree_and_a_half() {
    let believed = Rig::load(&testdata("rig_small.toml")).unwrap();
    let (truth, tilts) = mounted_off(&believed);
    let rest = scratch("rest");
    let positions = [(0.0, 0.0), (0.2, 0.0), (-0.2, 0.15), (0.0, -0.2), (0.15, 0.2)];
    film(&rest, &truth, &believed, &rest_trajectory(&positions, 8), positions.len() as f64 * 8.0 / 60.0, 7);
    let rep = zero_recordings(&[rest.to_path_buf()], &believed, &mut |_, _| {}).unwrap();
    for (c, (roll, pitch)) in rep.cameras.iter().zip(tilts) {
        eprintln!("{c:?}");
        // Camera y cannot tell (0, 0) from (0.2, 0): both put the cable in the same plane.
        assert!(c.positions >= positions.len() - 1, "{c:?}");
        assert!((c.roll_rad - roll).abs() < 0.02f64.to_radians(), "roll {} vs {roll}", c.roll_rad);
        let p = c.pitch_rad.expect("pitch observable from these positions");
        assert!((p - pitch).abs() < 0.02f64.to_radians(), "pitch {p} vs {pitch}");
        assert!(c.after_rms_rad < 2e-4 && c.before_rms_rad > 1e-2, "{c:?}");
    }
    let poses = scratch("poses");
    film(&poses, &truth, &believed, &random_poses(30, 9), 30.0 / 60.0, 8);
    let before = rms_error(&poses, &believed);
    let after = rms_error(&poses, &rep.rig);
    let ideal = rms_error(&poses, &truth);
    eprintln!("random poses RMS error: believed rig {before:.2e}, after zero {after:.2e}, true rig {ideal:.2e} rad");
    assert!(before > 5e-3, "{before}");
    assert!(after <= 3e-4, "{after}");
}

/// One position: roll still corrected, pitch reported not observable (not guessed).
#[test]
fn one_position_leaves_pitch_unobservable() {
    let believed = Rig::load(&testdata("rig_small.toml")).unwrap();
    let (truth, tilts) = mounted_off(&believed);
    let rest = scratch("rest1");
    film(&rest, &truth, &believed, &rest_trajectory(&[(0.03, -0.02)], 12), 12.0 / 60.0, 5);
    let rep = zero_recordings(&[rest.to_path_buf()], &believed, &mut |_, _| {}).unwrap();
    for (c, (roll, _)) in rep.cameras.iter().zip(tilts) {
        assert!(c.pitch_rad.is_none(), "{c:?}");
        assert!((c.roll_rad - roll).abs() < 0.05f64.to_radians(), "{c:?}");
        assert!(c.after_rms_rad < 2e-4, "{c:?}");
    }
}

/// A load still swinging (5e-3 rad, 0.5 Hz) is refused, with the swing measured.
#[test]
fn a_swinging_load_is_not_a_rest_recording() {
    let believed = Rig::load(&testdata("rig_small.toml")).unwrap();
    let dir = scratch("swinging");
    let samples = (0..2100)
        .map(|k| {
            let t = k as f64 * 1e-3;
            (t, Vector2::new(0.0, 0.0), Vector2::new(5e-3 * (3.2 * t).sin(), 2e-3 * (3.2 * t).cos()))
        })
        .collect();
    film(&dir, &believed, &believed, &Trajectory { samples }, 2.0, 3);
    match zero_recordings(&[dir.to_path_buf()], &believed, &mut |_, _| {}) {
        Err(VisionError::NotAtRest { camera, swing_rad, .. }) => {
            assert_eq!(camera, "x");
            assert!(swing_rad > 4.5e-3 && swing_rad < 5.5e-3, "{swing_rad}");
        }
        other => panic!("{other:?}"),
    }
}

// ---------------------------------------------------------------------------------------
// Length.

/// 20 s of free swing of the spherical pendulum (h = 0.95 m), rendered at 30 Hz and
/// measured with a rig that says 1.2 m: h found within 2 %.
#[test]
fn cable_length_from_twenty_seconds_of_free_swing() {
    use craneswing_control::plant::{Plant, PlantParams};
    let prm = PlantParams::default();
    let mut plant = Plant::new(prm, Vector2::zeros(), Vector2::new(0.06, 0.0), Vector2::new(0.0, 0.12));
    let mut samples = Vec::new();
    for k in 0..20_100 {
        samples.push((k as f64 * 1e-3, Vector2::zeros(), plant.theta()));
        plant.step(1e-3, Vector2::zeros());
    }
    let truth_rig = Rig::load(&testdata("rig_small.toml")).unwrap();
    let mut believed = truth_rig.clone();
    believed.cable_length = 1.2;
    let dir = scratch("freeswing");
    let opts =
        SynthOptions { fps: 30.0, seconds: 20.0, seed: 12, look: RenderParams::default(), ..SynthOptions::default() };
    write_recording(&dir, &truth_rig, &Trajectory { samples }, &opts, &mut |_, _| {}).unwrap();
    std::fs::write(dir.join("rig.toml"), believed.to_toml()).unwrap();
    let (e, _) = length_from_recording(&dir, &believed, prm.g, &mut |_, _| {}).unwrap();
    eprintln!("{e:?}");
    let err = e.length_m / prm.cable_length - 1.0;
    eprintln!("h = {:.4} ± {:.4} m, error {:+.3} %", e.length_m, e.length_std_m, 100.0 * err);
    assert!(err.abs() < 0.02, "{e:?}");
    assert!(e.length_std_m < 0.01 * e.length_m, "{e:?}");
    // The error is the swing's amplitude effect, which the bias bound covers.
    assert!((e.length_m - prm.cable_length).abs() < 3.0 * e.length_std_m + e.amplitude_bias_m * 2.0, "{e:?}");
}
