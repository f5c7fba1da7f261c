//! Independent pieces of work on several threads, their results in the order of the work list
//! (whatever order the threads finish in): a study run with `--jobs N` writes the same files and
//! tables as with `--jobs 1`.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// Threads to use by default: the machine's available parallelism (1 if it cannot be told).
pub fn default_jobs() -> usize {
    std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get)
}

/// Runs `work(i)` for every `i` in `0..n` on up to `jobs` threads (each takes the next index
/// when it is free) and gives the results in index order. After an error no thread starts new
/// work; the error returned is the one of the lowest index among those that ran, as the
/// sequential loop (`jobs` = 1) would have stopped at it. A panicking piece is an error.
pub fn in_order<T: Send>(n: usize, jobs: usize, work: &(dyn Fn(usize) -> Result<T, String> + Sync)) -> Result<Vec<T>, String> {
    let next = AtomicUsize::new(0);
    let failed = AtomicBool::new(false);
    let mut slots: Vec<Option<Result<T, String>>> = (0..n).map(|_| None).collect();
    let threads = jobs.clamp(1, n.max(1));
    let finished: Vec<Vec<(usize, Result<T, String>)>> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..threads)
            .map(|_| {
                s.spawn(|| {
                    let mut mine = Vec::new();
                    while !failed.load(Ordering::SeqCst) {
                        let i = next.fetch_add(1, Ordering::SeqCst);
                        if i >= n {
                            break;
                        }
                        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| work(i))).unwrap_or_else(|_| Err(format!("piece {i} of the work panicked")));
                        if r.is_err() {
                            failed.store(true, Ordering::SeqCst);
                        }
                        mine.push((i, r));
                    }
                    mine
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap_or_default()).collect()
    });
    for (i, r) in finished.into_iter().flatten() {
        if let Some(slot) = slots.get_mut(i) {
            *slot = Some(r);
        }
    }
    let mut out = Vec::with_capacity(n);
    for (i, slot) in slots.into_iter().enumerate() {
        match slot {
            Some(Ok(t)) => out.push(t),
            Some(Err(e)) => return Err(e),
            // not started, after an error: pieces start in index order, so a failed one (which
            // comes first in this loop) always precedes the pieces that never started
            None => {
                return Err(format!("piece {i} of the work did not run after an error elsewhere"));
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// At least one thread, and no more than the CPUs this process may run on (its affinity
    /// mask, asked of the kernel).
    #[test]
    fn the_default_is_one_or_more_threads_and_no_more_than_the_usable_cpus() {
        // SAFETY: a zeroed cpu_set_t is an empty set, filled by sched_getaffinity for this process.
        let mut set: libc::cpu_set_t = unsafe { std::mem::zeroed() };
        // SAFETY: the size is the set's own.
        assert_eq!(unsafe { libc::sched_getaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &mut set) }, 0);
        // SAFETY: counts the bits of an initialized set.
        let cpus = usize::try_from(unsafe { libc::CPU_COUNT(&set) }).unwrap();
        let jobs = default_jobs();
        assert!(jobs >= 1 && jobs <= cpus.max(1), "{jobs} jobs, {cpus} CPUs");
    }

    #[test]
    fn the_results_come_in_index_order_on_any_number_of_threads() {
        let slow_first = |i: usize| -> Result<usize, String> {
            // the first pieces take longest: with several threads they finish last
            std::thread::sleep(std::time::Duration::from_millis(((8 - i) * 3) as u64));
            Ok(i * i)
        };
        let one = in_order(8, 1, &slow_first).unwrap();
        assert_eq!(one, (0..8).map(|i| i * i).collect::<Vec<_>>());
        for jobs in [2, 3, 8, 20] {
            assert_eq!(in_order(8, jobs, &slow_first).unwrap(), one, "{jobs} jobs");
        }
        assert!(in_order(0, 4, &slow_first).unwrap().is_empty());
    }

    #[test]
    fn an_error_is_the_lowest_failed_index_and_a_panic_is_an_error() {
        let work = |i: usize| -> Result<usize, String> { if i == 3 || i == 5 { Err(format!("bad {i}")) } else { Ok(i) } };
        assert_eq!(in_order(8, 1, &work).unwrap_err(), "bad 3");
        // pieces start in index order: whichever fails first, 3 has started and ends with its error
        for jobs in [2, 4, 8] {
            assert_eq!(in_order(8, jobs, &work).unwrap_err(), "bad 3", "{jobs} jobs");
        }
        let panics = |i: usize| -> Result<usize, String> { if i == 2 { panic!("boom") } else { Ok(i) } };
        assert!(in_order(4, 2, &panics).unwrap_err().contains("panicked"));
    }
}
