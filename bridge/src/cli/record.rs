//! `craneswing record`: the rig's cameras into a recording folder (or stills).

use super::*;
use anyhow::{Context, Result};
use craneswing_bridge::outln;
use craneswing_vision::{Axis, Rig};
use std::path::PathBuf;

#[derive(clap::Args)]
#[command(allow_negative_numbers = true)]
pub struct RecordArgs {
    /// Rig file naming live sources.
    #[arg(long)]
    rig: PathBuf,
    /// Output recording folder.
    #[arg(long)]
    out: PathBuf,
    /// How long to record (s).
    #[arg(long, required_unless_present = "stills")]
    seconds: Option<f64>,
    /// Save N stills per camera instead (chessboard views, rest positions): one per Enter
    /// on the terminal, or one every --interval seconds.
    #[arg(long, conflicts_with = "seconds")]
    stills: Option<usize>,
    /// With --stills: seconds between stills (default: wait for Enter).
    #[arg(long, requires = "stills")]
    interval: Option<f64>,
}

pub fn run(a: RecordArgs) -> Result<()> {
    use craneswing_vision::recording::{camera_dir, write_frame_index, MonoFrame};
    use craneswing_vision::source::{spawn_capture, CaptureEvent};
    let rig = Rig::load(&a.rig)?;
    // The rig file goes into the recording as it is, provenance comments included.
    let text = std::fs::read_to_string(&a.rig).with_context(|| format!("reading {}", a.rig.display()))?;
    if let Some(n) = a.stills {
        return super::stills::record_stills(&text, live_sources(&rig)?, &a.out, n, a.interval);
    }
    create_out_dir(&a.out)?;
    std::fs::write(a.out.join("rig.toml"), &text)?;
    let mut threads = Vec::new();
    // Frames written per camera, for the status line.
    let written: std::sync::Arc<[std::sync::atomic::AtomicU64; 2]> = Default::default();
    for (axis, src) in live_sources(&rig)? {
        let counter = written.clone();
        let name = if axis == Axis::X { "record-x" } else { "record-y" };
        let handle = spawn_capture(src, name, 256)?;
        let dir = a.out.join(camera_dir(axis));
        std::fs::create_dir_all(&dir)?;
        let seconds = a.seconds.unwrap_or(f64::INFINITY);
        let cam = rig.camera(axis).cloned().context("a live source without its camera")?;
        threads.push(std::thread::Builder::new().name(format!("{name}-writer")).spawn(
            move || -> Result<(usize, u64)> {
                let mut index = Vec::new();
                let mut first = None;
                let mut failure = None;
                loop {
                    match handle.rx.recv() {
                        Ok(CaptureEvent::Frame(f)) => {
                            let t0 = *first.get_or_insert(f.t_ns);
                            if (f.t_ns - t0) as f64 / 1e9 > seconds {
                                break;
                            }
                            let file = format!("{:06}.png", index.len());
                            let path = dir.join(&file);
                            let (w, h) = f.frame.size();
                            // A frame of another size than the rig's is not recorded: the
                            // recording stops with an error, keeping the frames before it.
                            if let Err(e) = cam.check_frame_size(w, h) {
                                failure = Some(e);
                                break;
                            }
                            match f.frame {
                                MonoFrame::U8 { data, .. } => image::GrayImage::from_raw(w as u32, h as u32, data)
                                    .context("frame size")?
                                    .save(&path)?,
                                MonoFrame::U16 { data, .. } => {
                                    image::ImageBuffer::<image::Luma<u16>, _>::from_raw(w as u32, h as u32, data)
                                        .context("frame size")?
                                        .save(&path)?
                                }
                            }
                            index.push((file, f.t_ns));
                            counter[(axis == Axis::Y) as usize].fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                        }
                        Ok(CaptureEvent::Error(e)) => eprintln!("warning: {e}"),
                        Ok(CaptureEvent::End) | Err(_) => break,
                    }
                }
                write_frame_index(&dir, &index)?;
                let n = index.len();
                let dropped = handle.stop();
                match failure {
                    Some(e) => Err(anyhow::Error::from(e).context(format!("recorded {n} frames, then"))),
                    None => Ok((n, dropped)),
                }
            },
        )?);
    }
    // A status line while recording (hidden when stderr is not a terminal).
    let bar = indicatif::ProgressBar::new_spinner();
    let started = std::time::Instant::now();
    while !threads.iter().all(|t| t.is_finished()) {
        std::thread::sleep(std::time::Duration::from_millis(200));
        let n = |i: usize| written[i].load(std::sync::atomic::Ordering::Relaxed);
        bar.set_message(format!(
            "recording {:.1} s{}: camera x {} frames, camera y {} frames",
            started.elapsed().as_secs_f64(),
            a.seconds.map_or(String::new(), |s| format!(" of {s:.1}")),
            n(0),
            n(1)
        ));
        bar.tick();
    }
    bar.finish_and_clear();
    for t in threads {
        let (n, dropped) = t.join().map_err(|_| anyhow::anyhow!("a writer thread panicked"))??;
        outln!("recorded {n} frames ({dropped} dropped by a full queue)")?;
    }
    outln!("recording in {}", a.out.display())?;
    Ok(())
}
