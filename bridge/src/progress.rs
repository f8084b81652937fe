//! Progress bars for long simulations: shown on stderr once a run has taken longer than
//! [`SHOW_AFTER`], never when stderr is not a terminal or when the caller asks for quiet
//! (`--json`), so that piped output and JSON stay clean.

use crate::error::Result;
use craneswing_control::{simulate_with_progress, Controller, Run, Scenario};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal as _;
use std::sync::mpsc;
use std::time::Duration;

/// A run shorter than this (wall time) shows no bar.
pub const SHOW_AFTER: Duration = Duration::from_secs(2);
/// How often a shown bar redraws on its own (its elapsed time goes on while the caller is
/// busy without updates, as while drc-plus plans its law before the motion).
const TICK: Duration = Duration::from_millis(200);

/// A bar that stays hidden until [`SHOW_AFTER`] has passed, then draws on stderr if it is a
/// terminal and `quiet` is false. A thread of its own (`progress-bar`) shows it, so that it
/// appears on time even when no update comes.
pub struct DelayedBar {
    bar: ProgressBar,
    /// Dropped (or sent to) when the work ends before the bar is shown.
    done: Option<mpsc::Sender<()>>,
    shower: Option<std::thread::JoinHandle<()>>,
    /// The message and style once the first update arrives (the work proper has begun).
    working: (String, ProgressStyle),
    updated: bool,
}

impl DelayedBar {
    /// A hidden bar counting `unit`s, labelled `before` until the first [`Self::update`]
    /// (the work before the counting starts), then `what`.
    pub fn preparing(before: &str, what: &str, unit: &str, quiet: bool) -> Self {
        let bar = ProgressBar::with_draw_target(None, ProgressDrawTarget::hidden());
        let template = format!("{{msg}} [{{bar:40}}] {{pos}}/{{len}} {unit} ({{elapsed}}, eta {{eta}})");
        let counting = ProgressStyle::with_template(&template)
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> ");
        // Until the counting starts, a spinner and the time spent.
        bar.set_style(
            ProgressStyle::with_template("{msg} {spinner} ({elapsed})")
                .unwrap_or_else(|_| ProgressStyle::default_spinner()),
        );
        bar.set_message(before.to_string());
        let (done, shower) = if !quiet && std::io::stderr().is_terminal() {
            let (tx, rx) = mpsc::channel::<()>();
            let shown = bar.clone();
            let spawned = std::thread::Builder::new().name("progress-bar".into()).spawn(move || {
                if rx.recv_timeout(SHOW_AFTER) == Err(mpsc::RecvTimeoutError::Timeout) {
                    shown.set_draw_target(ProgressDrawTarget::stderr());
                    shown.enable_steady_tick(TICK);
                }
            });
            match spawned {
                Ok(handle) => (Some(tx), Some(handle)),
                Err(e) => {
                    tracing::warn!("no progress bar: {e}");
                    (None, None)
                }
            }
        } else {
            (None, None)
        };
        Self { bar, done, shower, working: (what.to_string(), counting), updated: false }
    }

    /// `done` of `total` units.
    pub fn update(&mut self, done: u64, total: u64) {
        self.bar.set_length(total);
        self.bar.set_position(done);
        if !self.updated {
            // The counting starts now: the time spent before it says nothing of the rate.
            self.updated = true;
            self.bar.set_style(self.working.1.clone());
            self.bar.set_message(self.working.0.clone());
            self.bar.reset_eta();
        }
    }

    /// Remove the bar.
    pub fn finish(mut self) {
        drop(self.done.take());
        if let Some(handle) = self.shower.take() {
            if handle.join().is_err() {
                tracing::warn!("the progress-bar thread panicked");
            }
        }
        self.bar.finish_and_clear();
    }
}

/// [`craneswing_control::simulate`] with a bar over simulated seconds (`quiet`: never shown),
/// drc-plus's replans returned `replan_delay` s late (`None`: in place).
/// Before the motion drc-plus plans its law (up to seconds on a long path): the bar says so.
pub fn simulate_with_bar(sc: &Scenario, controller: Controller, replan_delay: Option<f64>, quiet: bool) -> Result<Run> {
    let what = format!("simulating {} with {}", sc.name, controller.name());
    let before = if controller == Controller::DrcPlus { format!("{what}: planning the law") } else { what.clone() };
    let mut bar = DelayedBar::preparing(&before, &what, "s", quiet);
    let run =
        simulate_with_progress(sc, controller, replan_delay, &mut |t, t_max| bar.update(t as u64, t_max.ceil() as u64));
    bar.finish();
    Ok(run?)
}
