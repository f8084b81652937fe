//! Drift-free periodic scheduling on CLOCK_MONOTONIC.

pub use craneswing_vision::source::monotonic_ns;

/// Sleep until `deadline_ns` (monotonic). Sleeps the bulk, then spins the last 200 µs:
/// the kernel's timer slack would otherwise add ~50–100 µs of jitter to a 1 ms loop.
pub fn sleep_until(deadline_ns: i64) {
    loop {
        let now = monotonic_ns();
        let left = deadline_ns - now;
        if left <= 0 {
            return;
        }
        if left > 200_000 {
            std::thread::sleep(std::time::Duration::from_nanos((left - 150_000) as u64));
        } else {
            std::hint::spin_loop();
        }
    }
}

/// A periodic schedule: tick k is due at `start + k·period`, whatever earlier ticks cost,
/// so lateness never accumulates into drift.
#[derive(Debug, Clone, Copy)]
pub struct Schedule {
    start_ns: i64,
    period_ns: i64,
    k: u64,
}

impl Schedule {
    /// Tick 0 due at `start_ns`.
    pub fn new(start_ns: i64, period_ns: i64) -> Self {
        Self { start_ns, period_ns, k: 0 }
    }

    /// Wait for the next tick; returns (tick index, deadline, lateness in ns).
    pub fn wait(&mut self) -> (u64, i64, i64) {
        let deadline = self.start_ns + self.k as i64 * self.period_ns;
        sleep_until(deadline);
        let late = monotonic_ns() - deadline;
        let k = self.k;
        self.k += 1;
        (k, deadline, late)
    }

    /// Skip ticks already missed by more than a period (an overrun); returns how many.
    pub fn skip_missed(&mut self) -> u64 {
        let now = monotonic_ns();
        let due = (now - self.start_ns) / self.period_ns;
        if due > self.k as i64 {
            let n = due as u64 - self.k;
            self.k = due as u64;
            n
        } else {
            0
        }
    }
}
