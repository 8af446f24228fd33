//! Work split over the cores (rayon) with the feature `parallel`, in order on the
//! calling thread without it: the one place that switches, so that callers read the
//! same either way. Results never depend on the split.

/// Runs `f` on each item with a scratch value made by `init` (once per worker): on
/// all cores when `parallel` holds and the feature is on, else in order here.
pub(crate) fn for_each_with<I: Send, S>(
    items: impl Iterator<Item = I>,
    parallel: bool,
    init: impl Fn() -> S + Sync + Send,
    f: impl Fn(&mut S, I) + Sync + Send,
) {
    #[cfg(feature = "parallel")]
    if parallel {
        use rayon::prelude::*;
        let items: Vec<I> = items.collect();
        items.into_par_iter().for_each_init(init, f);
        return;
    }
    let _ = parallel;
    let mut scratch = init();
    for item in items {
        f(&mut scratch, item);
    }
}

/// `f(i)` for each `i` of `range`, in order: computed on all cores when `parallel`
/// holds and the feature is on (the command line checks files this way).
pub fn map_range<T: Send>(
    range: std::ops::Range<usize>,
    parallel: bool,
    f: impl Fn(usize) -> T + Sync + Send,
) -> Vec<T> {
    #[cfg(feature = "parallel")]
    if parallel {
        use rayon::prelude::*;
        return range.into_par_iter().map(f).collect();
    }
    let _ = parallel;
    range.map(f).collect()
}
