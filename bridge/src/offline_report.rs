//! What `offline` tells about a run besides the CSV: the swing's dominant frequency
//! (`swing_hz`, from a Lomb–Scargle periodogram of the valid samples, gaps and all) and
//! the `--plot` picture: θ_X, θ_Y against t with the invalid samples marked, and the
//! spectrum with its peak.

use crate::error::{BridgeError, Result};
use crate::plot::{chart_in, draw_legend};
use craneswing_vision::offline::AngleRow;
use craneswing_vision::spectrum::{spectrum, Spectrum};
use plotters::prelude::*;
use std::path::Path;

/// The periodograms of θ_X and θ_Y over the valid samples (`None` where too few).
pub fn swing_spectra(rows: &[AngleRow]) -> [Option<Spectrum>; 2] {
    let series = |f: fn(&AngleRow) -> Option<f64>| -> Vec<(f64, f64)> {
        rows.iter().filter(|r| r.valid).filter_map(|r| Some((r.t_ns as f64 * 1e-9, f(r)?))).collect()
    };
    [spectrum(&series(|r| r.theta_x)), spectrum(&series(|r| r.theta_y))]
}

/// The swing frequency (Hz) when either angle shows a clear oscillation: the clearer of the
/// two, with its axis name and explained variance fraction.
pub fn swing_frequency(spectra: &[Option<Spectrum>; 2]) -> Option<(f64, &'static str, f64)> {
    spectra
        .iter()
        .zip(["x", "y"])
        .filter_map(|(s, axis)| {
            let s = s.as_ref()?;
            Some((s.clear_frequency()?, axis, s.peak_fraction))
        })
        .max_by(|a, b| a.2.total_cmp(&b.2))
}

/// Draw `path`: θ_X and θ_Y (degrees) against t with invalid samples marked on the time
/// axis, and below it the spectrum with its dominant frequency.
pub fn write_offline_plot(path: &Path, rows: &[AngleRow], spectra: &[Option<Spectrum>; 2]) -> Result<()> {
    let perr = |message: String| BridgeError::Plot { path: path.to_path_buf(), message };
    crate::plot::ensure_font().map_err(perr)?;
    let deg = 180.0 / std::f64::consts::PI;
    let t = |r: &AngleRow| r.t_ns as f64 * 1e-9;
    let series = |f: fn(&AngleRow) -> Option<f64>| -> Vec<(f64, f64)> {
        rows.iter().filter(|r| r.valid).filter_map(|r| Some((t(r), f(r)? * deg))).collect()
    };
    let (sx, sy) = (series(|r| r.theta_x), series(|r| r.theta_y));
    let invalid: Vec<f64> = rows.iter().filter(|r| !r.valid).map(t).collect();
    let (t0, t1) = rows.iter().map(t).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    let (t0, t1) = if t0.is_finite() && t1 > t0 { (t0, t1) } else { (0.0, 1.0) };
    let (mut y0, mut y1) =
        sx.iter().chain(&sy).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p.1), b.max(p.1)));
    if !(y0.is_finite() && y1 > y0) {
        (y0, y1) = (-1.0, 1.0);
    }
    let pad = 0.08 * (y1 - y0);
    let (y0, y1) = (y0 - pad, y1 + pad);
    let mut canvas = crate::plot::Canvas::new((1200, 840));
    {
        let root = canvas.root();
        root.fill(&WHITE).map_err(|e| perr(e.to_string()))?;
        let (top, bottom) = root.split_vertically(440);
        let valid = rows.iter().filter(|r| r.valid).count();
        let caption = format!("swing: {valid} of {} samples valid (invalid: red marks on the axis)", rows.len());
        let mut chart = chart_in(&top, &caption, (t0..t1, y0..y1), ("t (s)", "theta (deg)")).map_err(perr)?;
        for (pts, label, color) in [(&sx, "theta_X", RGBColor(200, 30, 30)), (&sy, "theta_Y", RGBColor(30, 90, 200))] {
            if pts.is_empty() {
                continue;
            }
            chart
                .draw_series(pts.iter().map(|p| Circle::new(*p, 2, color.filled())))
                .map_err(|e| perr(e.to_string()))?
                .label(label)
                .legend(move |(x, y)| Circle::new((x + 10, y), 4, color.filled()));
        }
        let mark = y0 + 0.02 * (y1 - y0);
        chart
            .draw_series(invalid.iter().map(|t| Cross::new((*t, mark), 4, RED.stroke_width(2))))
            .map_err(|e| perr(e.to_string()))?
            .label("invalid (valid = 0)")
            .legend(|(x, y)| Cross::new((x + 10, y), 4, RED.stroke_width(2)));
        draw_legend(&mut chart).map_err(perr)?;
        // Spectrum.
        let f_max = spectra.iter().flatten().filter_map(|s| s.points.last().map(|p| p.0)).fold(0.0, f64::max);
        let f_max = if f_max > 0.0 { f_max.min(5.0) } else { 5.0 };
        let peak = swing_frequency(spectra);
        let title = match peak {
            Some((f, axis, frac)) => format!(
                "spectrum (Lomb-Scargle): dominant {f:.3} Hz on theta_{}, explains {:.0} %",
                axis.to_uppercase(),
                frac * 100.0
            ),
            None => "spectrum (Lomb-Scargle): no clear oscillation".to_string(),
        };
        let mut chart =
            chart_in(&bottom, &title, (0.0..f_max, 0.0..1.05), ("f (Hz)", "variance explained")).map_err(perr)?;
        for (s, label, color) in spectra
            .iter()
            .zip([("theta_X", RGBColor(200, 30, 30)), ("theta_Y", RGBColor(30, 90, 200))])
            .filter_map(|(s, (l, c))| Some((s.as_ref()?, l, c)))
        {
            let pts: Vec<(f64, f64)> = s.points.iter().copied().filter(|p| p.0 <= f_max).collect();
            chart
                .draw_series(LineSeries::new(pts, color.stroke_width(2)))
                .map_err(|e| perr(e.to_string()))?
                .label(label)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(3)));
        }
        if let Some((f, _, _)) = peak {
            chart
                .draw_series(LineSeries::new(vec![(f, 0.0), (f, 1.05)], BLACK.stroke_width(1)))
                .map_err(|e| perr(e.to_string()))?
                .label(format!("{f:.3} Hz"))
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(1)));
        }
        draw_legend(&mut chart).map_err(perr)?;
        root.present().map_err(|e| perr(e.to_string()))?;
    }
    canvas.save(path).map_err(perr)
}
