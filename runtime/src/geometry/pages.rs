//! Large read-mostly arrays (the BVH's nodes and triangle packets) on transparent huge pages.
//!
//! A ray on a 1M-triangle mesh touches about ten nodes and packets scattered over ~70 MB:
//! with 4 KiB pages nearly every one of those accesses also misses the TLB (its second level
//! covers a few MiB), and the page walk adds to the cache miss. With 2 MiB pages the whole
//! structure needs a few dozen TLB entries. Linux backs anonymous memory with huge pages only
//! where asked (`madvise` mode, the common default), hence the advice below; the gain it
//! brings on the 1M-triangle mesh is logged in `docs/perf.md`.

/// A copy of `items` in a fresh allocation that the kernel is asked to back with
/// transparent huge pages (a hint: where it is not honoured, this is an ordinary copy).
pub(crate) fn on_huge_pages<T: Copy>(items: &[T]) -> Vec<T> {
    let mut out: Vec<T> = Vec::with_capacity(items.len());
    // Before the copy: pages the copy first touches are then faulted in as huge ones.
    advise(out.as_ptr().cast(), std::mem::size_of_val(items));
    out.extend_from_slice(items);
    out
}

/// Below one huge page there is nothing to gain.
const HUGE_PAGE: usize = 2 << 20;

#[cfg(target_os = "linux")]
fn advise(ptr: *const u8, len: usize) {
    const PAGE: usize = 4096;
    if len < HUGE_PAGE {
        return;
    }
    // madvise wants a page-aligned start; the kernel uses the 2 MiB-aligned parts inside.
    let start = (ptr as usize).next_multiple_of(PAGE);
    let end = (ptr as usize + len) & !(PAGE - 1);
    if end > start {
        // SAFETY: MADV_HUGEPAGE only changes how the kernel backs the range with physical
        // memory; it never changes the contents or validity of any byte (unlike, say,
        // MADV_DONTNEED), and the range lies inside an allocation this function's caller
        // owns. The result is ignored on purpose: the advice is optional (EINVAL where
        // transparent huge pages are disabled).
        #[allow(unsafe_code)]
        unsafe {
            libc::madvise(start as *mut libc::c_void, end - start, libc::MADV_HUGEPAGE);
        }
    }
}

#[cfg(not(target_os = "linux"))]
fn advise(_ptr: *const u8, _len: usize) {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_copy_is_the_same_data() {
        let big: Vec<u64> = (0..(HUGE_PAGE as u64 / 4)).map(|i| i * 7 + 1).collect();
        assert_eq!(on_huge_pages(&big), big);
        let small = [1u8, 2, 3];
        assert_eq!(on_huge_pages(&small), small);
        assert!(on_huge_pages::<u32>(&[]).is_empty());
    }
}
