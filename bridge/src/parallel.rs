//! Independent jobs of a batch study (`simulate --sweep`) on as many threads as the machine
//! has, their results in the jobs' order, so that the study's files do not depend on how
//! many threads ran it. The jobs themselves stay single-threaded and deterministic.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc;

/// Run `job(i)` for every `i < n` on up to `threads` named threads (`{name}-{k}`), and
/// return the results in index order. `progress(done, n)` is called on this thread after
/// each job ends. The first error (lowest index among those run) is returned once the
/// running jobs end; no new job starts after an error. When no thread can be spawned, the
/// jobs run here.
pub fn run_indexed<T: Send, E: Send>(
    name: &str,
    n: usize,
    threads: usize,
    job: &(dyn Fn(usize) -> Result<T, E> + Sync),
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Vec<T>, E> {
    let next = AtomicUsize::new(0);
    let mut slots: Vec<Option<T>> = std::iter::repeat_with(|| None).take(n).collect();
    let mut first_error: Option<(usize, E)> = None;
    let mut done = 0;
    let mut record = |i: usize, r: Result<T, E>, first_error: &mut Option<(usize, E)>| {
        match r {
            Ok(v) => slots[i] = Some(v),
            Err(e) => {
                if first_error.as_ref().is_none_or(|(j, _)| i < *j) {
                    *first_error = Some((i, e));
                }
            }
        }
        done += 1;
        progress(done, n);
    };
    std::thread::scope(|scope| {
        let (tx, rx) = mpsc::channel();
        let mut spawned = 0;
        for k in 0..threads.min(n) {
            let (tx, next) = (tx.clone(), &next);
            let worker = move || loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                if i >= n {
                    break;
                }
                let r = job(i);
                if r.is_err() {
                    // Stop handing out jobs: the study fails with this error anyway.
                    next.store(n, Ordering::Relaxed);
                }
                if tx.send((i, r)).is_err() {
                    break;
                }
            };
            match std::thread::Builder::new().name(format!("{name}-{k}")).spawn_scoped(scope, worker) {
                Ok(_) => spawned += 1,
                Err(e) => tracing::warn!("{name}: could not start thread {k} ({e}); running on {spawned}"),
            }
        }
        drop(tx);
        for (i, r) in rx {
            record(i, r, &mut first_error);
        }
        if spawned == 0 {
            loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                if i >= n {
                    break;
                }
                let r = job(i);
                let failed = r.is_err();
                record(i, r, &mut first_error);
                if failed {
                    break;
                }
            }
        }
    });
    if let Some((_, e)) = first_error {
        return Err(e);
    }
    // Every slot is filled when no job failed: each index was handed out exactly once.
    Ok(slots.into_iter().flatten().collect())
}

/// The threads a batch study uses: all the machine has (1 when that cannot be told).
pub fn available_threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The results come back in index order whatever the threads' interleaving, and
    /// progress counts every job once, up to n.
    #[test]
    fn results_keep_the_jobs_order() {
        for threads in [1, 3, 8] {
            let mut seen = Vec::new();
            let out: Vec<usize> =
                run_indexed::<_, ()>("t", 50, threads, &|i| Ok(i * i), &mut |d, n| seen.push((d, n))).unwrap();
            assert_eq!(out, (0..50).map(|i| i * i).collect::<Vec<_>>());
            assert_eq!(seen, (1..=50).map(|d| (d, 50)).collect::<Vec<_>>());
        }
    }

    /// A failing job fails the whole run, with the error of the lowest failing index when
    /// several fail.
    #[test]
    fn an_error_is_returned_not_dropped() {
        let r = run_indexed("t", 20, 1, &|i| if i == 7 || i == 12 { Err(i) } else { Ok(i) }, &mut |_, _| {});
        assert_eq!(r, Err(7));
        let r = run_indexed("t", 20, 4, &|i| if i >= 5 { Err(i) } else { Ok(i) }, &mut |_, _| {});
        assert!(matches!(r, Err(i) if i >= 5), "{r:?}");
    }

    /// No jobs: no threads, no progress, an empty result.
    #[test]
    fn no_jobs_no_results() {
        let r: Result<Vec<u8>, ()> = run_indexed("t", 0, 4, &|_| Ok(1), &mut |_, _| panic!("progress without a job"));
        assert_eq!(r, Ok(Vec::new()));
    }
}
