//! Plain-Rust work split over the CPU's cores (no network features needed: the fuzz build uses it too).

/// `f` over `0..n` cut into one contiguous range per core (fewer when `n` is small), run on scoped
/// threads; one result per range, in order, `Err` where that thread panicked.
pub fn split_over_cores<T: Send>(
    n: usize,
    f: impl Fn(std::ops::Range<usize>) -> T + Sync,
) -> Vec<std::thread::Result<T>> {
    let threads = std::thread::available_parallelism()
        .map_or(1, |c| c.get())
        .clamp(1, n.max(1));
    let chunk = n.div_ceil(threads).max(1);
    std::thread::scope(|s| {
        let jobs: Vec<_> = (0..n)
            .step_by(chunk)
            .map(|lo| {
                let f = &f;
                s.spawn(move || f(lo..(lo + chunk).min(n)))
            })
            .collect();
        jobs.into_iter().map(|j| j.join()).collect()
    })
}
