//! The two parallel helpers of the DEM core: contiguous splitting of mutable slices, and a
//! recursive `rayon::join` that keeps a stable chunk-to-worker affinity.

/// Runs `f` on every item in parallel by recursive `rayon::join`, returning the results in item
/// order. The calling worker always takes the first half, so with two threads chunk 0 runs on
/// the same worker every time (and the integrator and the force kernel share that affinity).
pub(crate) fn in_chunks<T: Send, R: Send>(
    mut items: Vec<T>,
    f: &(impl Fn(T) -> R + Sync),
) -> Vec<R> {
    if items.len() <= 1 {
        return items.into_iter().map(f).collect();
    }
    let tail = items.split_off(items.len() / 2);
    let (mut head, tail) = rayon::join(|| in_chunks(items, f), || in_chunks(tail, f));
    head.extend(tail);
    head
}

/// Splits the first `len` elements off `slice`, leaving the rest in it.
pub(crate) fn split_front<'a, T>(slice: &mut &'a mut [T], len: usize) -> &'a mut [T] {
    let (front, rest) = std::mem::take(slice).split_at_mut(len);
    *slice = rest;
    front
}
