//! Virtual cameras: film the robot simulator's load through the rig's camera model with
//! the vision renderer, at a fixed rate on CLOCK_MONOTONIC, as a [`FrameSource`]. With them
//! the whole loop (frames → vision → channel → DRC → UDP → plant) runs on one machine.

use crate::clock::{monotonic_ns, sleep_until};
use crate::robot_sim::PlantSnapshot;
use craneswing_vision::recording::MonoFrame;
use craneswing_vision::render::{render, CableView, RenderParams};
use craneswing_vision::source::{FrameSource, TimedFrame};
use craneswing_vision::{CameraConfig, Result};
use nalgebra::Point3;
use std::sync::{Arc, Mutex};

/// One virtual camera.
pub struct VirtualCamera {
    cam: CameraConfig,
    cable_length: f64,
    cable_diameter: f64,
    look: RenderParams,
    snapshot: Arc<Mutex<PlantSnapshot>>,
    period_ns: i64,
    next_ns: i64,
    seq: u64,
    seed: u64,
    end_ns: Option<i64>,
}

impl VirtualCamera {
    /// A camera at `fps`, first frame `offset_ns` from now; it ends after `seconds` if given.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        cam: CameraConfig,
        cable_length: f64,
        cable_diameter: f64,
        look: RenderParams,
        snapshot: Arc<Mutex<PlantSnapshot>>,
        fps: f64,
        offset_ns: i64,
        seed: u64,
    ) -> Self {
        let now = monotonic_ns();
        Self {
            cam,
            cable_length,
            cable_diameter,
            look,
            snapshot,
            period_ns: (1e9 / fps) as i64,
            next_ns: now + offset_ns,
            seq: 0,
            seed,
            end_ns: None,
        }
    }

    /// Stop delivering frames at `end_ns` (monotonic): none is exposed after it.
    pub fn until(mut self, end_ns: i64) -> Self {
        self.end_ns = Some(end_ns);
        self
    }
}

/// The exposure slot after the one due at `due_ns`, for a frame exposed at `now_ns`: the next
/// on the camera's clock, or, where the camera is behind it, the first after `now_ns`. A
/// camera's exposures run on its own clock, so one that is late drops the frames it missed,
/// as a real camera does, instead of exposing them in a burst stamped "now". Such a burst
/// went on past the camera's end: beside eight CPU hogs on 2 cores, the closed-loop test's
/// cameras, stopped at 1.0 s, left its loop no stale tick (6 runs of 6).
fn next_exposure(due_ns: i64, period_ns: i64, now_ns: i64) -> i64 {
    let next = due_ns + period_ns;
    if next > now_ns {
        next
    } else {
        next + ((now_ns - next) / period_ns + 1) * period_ns
    }
}

impl FrameSource for VirtualCamera {
    fn next_frame(&mut self) -> Result<Option<TimedFrame>> {
        if self.end_ns.is_some_and(|e| self.next_ns > e) {
            return Ok(None);
        }
        sleep_until(self.next_ns);
        // The exposure: the plant state now.
        let t_ns = monotonic_ns();
        // A camera that is behind (a loaded machine starved this thread) exposes nothing
        // after its end and skips the slots it missed ([`next_exposure`]).
        if self.end_ns.is_some_and(|e| t_ns > e) {
            return Ok(None);
        }
        let snap = self.snapshot.lock().map(|s| *s).unwrap_or_else(|p| *p.into_inner());
        self.next_ns = next_exposure(self.next_ns, self.period_ns, t_ns);
        let view = CableView { attachment: Point3::new(snap.q.x, snap.q.y, 0.0), theta: snap.theta, visible: true };
        // The robot's current cable length (hoisting), else the rig's.
        let length = if snap.cable_length > 0.0 { snap.cable_length } else { self.cable_length };
        let f = render(&self.cam, length, self.cable_diameter, &view, &self.look, self.seed.wrapping_add(self.seq));
        let seq = self.seq;
        self.seq += 1;
        Ok(Some(TimedFrame { t_ns, seq, frame: MonoFrame::U8 { width: f.width, height: f.height, data: f.to_u8() } }))
    }

    fn describe(&self) -> String {
        format!("virtual camera {:?}", self.cam.axis)
    }
}

/// Serve a virtual camera's frames over TCP as a raw GRAY8 byte stream (frame after frame,
/// `width × height` bytes each) on `127.0.0.1:port`, so another process can read it as a
/// GStreamer source (see [`gstreamer_source_for`]). One client at a time. A slow client
/// loses the oldest frames, never stalls the robot.
pub fn serve_camera(
    cam: VirtualCamera,
    name: &str,
    listener: std::net::TcpListener,
) -> std::io::Result<craneswing_vision::source::CaptureHandle> {
    let handle = craneswing_vision::source::spawn_capture(Box::new(cam), name, 4)?;
    let rx = handle.rx.clone();
    std::thread::Builder::new().name(format!("{name}-tcp")).spawn(move || {
        use craneswing_vision::source::CaptureEvent;
        use std::io::Write;
        for conn in listener.incoming() {
            let Ok(mut conn) = conn else { continue };
            let _ = conn.set_nodelay(true);
            // Skip what queued up while nobody listened: start with fresh frames.
            while rx.try_recv().is_ok() {}
            loop {
                match rx.recv() {
                    Ok(CaptureEvent::Frame(f)) => {
                        let MonoFrame::U8 { data, .. } = f.frame else { continue };
                        if conn.write_all(&data).is_err() {
                            break; // client left: wait for the next one
                        }
                    }
                    Ok(CaptureEvent::Error(_)) => {}
                    Ok(CaptureEvent::End) | Err(_) => return,
                }
            }
        }
    })?;
    Ok(handle)
}

/// The rig `source` string that reads [`serve_camera`]'s stream.
pub fn gstreamer_source_for(cam: &CameraConfig, port: u16, fps: f64) -> String {
    format!(
        "gstreamer:tcpclientsrc host=127.0.0.1 port={port} ! rawvideoparse width={} height={} format=gray8 framerate={}/1 ! appsink sync=false",
        cam.width,
        cam.height,
        fps.round() as u32
    )
}

#[cfg(test)]
mod tests {
    use super::next_exposure;

    /// On time, the next slot; late, the first slot after now, on the same grid.
    #[test]
    fn a_late_camera_skips_the_exposures_it_missed() {
        let p = 16_666_666;
        assert_eq!(next_exposure(0, p, 3_000_000), p);
        assert_eq!(next_exposure(0, p, p - 1), p);
        // Exposed 2.5 periods late: slots 1 and 2 are gone, slot 3 is next.
        assert_eq!(next_exposure(0, p, 5 * p / 2), 3 * p);
        // Exactly on a later slot: that one is taken now, the one after is next.
        assert_eq!(next_exposure(0, p, 2 * p), 3 * p);
        assert_eq!(next_exposure(7, p, 7 + 10 * p + 1), 7 + 11 * p);
    }
}
