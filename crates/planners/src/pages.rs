//! Per-cell arrays in memory the kernel may back with 2 MiB pages.
//!
//! A search over a million-cell map walks its per-cell arrays (the padded costs, the tentative
//! costs and links, a replanner's reference field) in wavefront order: each
//! expansion reads and writes three rows of several arrays of up to 8 MB each, scattered over
//! thousands of 4 KiB pages — more than the processor's TLB maps, so many loads first walk the
//! page tables. [`Pages`] puts an array of 2 MiB or more in its own anonymous mapping, aligned
//! to 2 MiB, and asks the kernel for transparent huge pages there (`madvise(MADV_HUGEPAGE)`,
//! which takes effect where `/sys/kernel/mm/transparent_hugepage/enabled` is `madvise` or
//! `always`). Nothing else changes: the same values in the same order, so the same results;
//! where the kernel declines (or on other systems) the pages are simply small. Smaller arrays
//! live in a plain `Vec`.
//!
//! A dropped mapping is kept as a spare (`SPARES`) and handed to the next array of the same
//! mapped size: the online loop builds a new graph of the same map at every replan, and a full
//! cost-to-go takes two threads' fields and its output (three arrays of a map's size, and one
//! of half of it), whose fresh huge pages the kernel would otherwise zero (and fault in) each
//! time. The spares are the last mappings dropped, up to [`SPARE_BYTES`] in all, and always
//! the last one whatever its size: memory the arrays they came from held until then.
//!
//! Measured on the 1000² study episode (docs/scale.md, changes 10 and 13).

use std::marker::PhantomData;
use std::ops::{Deref, DerefMut};
use std::sync::{Mutex, PoisonError};

use bytemuck::Pod;
use memmap2::{MmapMut, MmapOptions};

/// The size of a transparent huge page on x86-64 and most aarch64 kernels, and the size from
/// which an array gets its own mapping.
const HUGE_PAGE: usize = 2 << 20;

/// The last dropped mappings, latest last, for the next arrays of their sizes (see the module
/// documentation).
static SPARES: Mutex<Vec<MmapMut>> = Mutex::new(Vec::new());

/// The spares kept beyond the last one dropped, in bytes: the arrays of a full cost-to-go on a
/// 1000² map (about 34 MB) fit; on a 4000² map only the last one is kept, as when one spare was
/// (its arrays are 64–128 MB each, and a 4000² episode runs within 2 GB).
const SPARE_BYTES: usize = 64 << 20;

/// A fixed-length array of plain values (see the module documentation).
pub(crate) struct Pages<T: Pod> {
    mem: Mem<T>,
}

enum Mem<T> {
    Heap(Vec<T>),
    /// `bytes` bytes from `offset` (a multiple of [`HUGE_PAGE`] from the page-aligned start of
    /// `map`, so aligned for any `T`) are the array.
    Mapped {
        map: MmapMut,
        offset: usize,
        bytes: usize,
        values: PhantomData<T>,
    },
}

impl<T: Pod> Pages<T> {
    /// `n` copies of `value`. Where `value` is all zero bits, a mapped array is not written:
    /// its pages are the kernel's zero pages until first used.
    pub(crate) fn filled(n: usize, value: T) -> Self {
        match Self::mapped(n) {
            Some((mut out, fresh)) => {
                if !fresh || bytemuck::bytes_of(&value).iter().any(|&b| b != 0) {
                    out.fill(value);
                }
                out
            }
            None => Self { mem: Mem::Heap(vec![value; n]) },
        }
    }

    /// `n` values for a caller that writes every one of them before reading any: zeros, or what
    /// an earlier array left (any bit pattern is a valid `T`).
    pub(crate) fn scratch(n: usize) -> Self {
        match Self::mapped(n) {
            Some((out, _)) => out,
            None => Self { mem: Mem::Heap(vec![T::zeroed(); n]) },
        }
    }

    /// A copy of `values`.
    pub(crate) fn from_slice(values: &[T]) -> Self {
        match Self::mapped(values.len()) {
            Some((mut out, _)) => {
                out.copy_from_slice(values);
                out
            }
            None => Self { mem: Mem::Heap(values.to_vec()) },
        }
    }

    /// Whether the array has its own mapping advised for huge pages.
    pub(crate) fn is_mapped(&self) -> bool {
        matches!(self.mem, Mem::Mapped { .. })
    }

    /// A mapping of `n` values, if they take at least a huge page and the system gives the
    /// mapping, and whether it is fresh (zeroed) rather than the spare (what an earlier array
    /// left).
    fn mapped(n: usize) -> Option<(Self, bool)> {
        let bytes = n.checked_mul(size_of::<T>())?;
        if bytes < HUGE_PAGE {
            return None;
        }
        // One huge page more than the array needs, so that a 2 MiB-aligned start lies inside;
        // pages never touched take no memory.
        let len = bytes.checked_next_multiple_of(HUGE_PAGE)?.checked_add(HUGE_PAGE)?;
        let spare = {
            let mut spares = SPARES.lock().unwrap_or_else(PoisonError::into_inner);
            spares.iter().rposition(|m| m.len() == len).map(|i| spares.remove(i))
        };
        let (map, fresh) = match spare {
            Some(map) => (map, false),
            None => {
                let map = MmapOptions::new().len(len).map_anon().ok()?;
                #[cfg(target_os = "linux")]
                {
                    // Only a hint: a kernel without transparent huge pages refuses it, and the
                    // array is then on small pages, with the same contents.
                    let _ = map.advise(memmap2::Advice::HugePage);
                }
                (map, true)
            }
        };
        let offset = (HUGE_PAGE - map.as_ptr().addr() % HUGE_PAGE) % HUGE_PAGE;
        Some((Self { mem: Mem::Mapped { map, offset, bytes, values: PhantomData } }, fresh))
    }
}

impl<T: Pod> Drop for Pages<T> {
    /// A mapping becomes the latest spare; the oldest beyond [`SPARE_BYTES`] are unmapped
    /// (outside the lock).
    fn drop(&mut self) {
        if let Mem::Mapped { map, .. } = std::mem::replace(&mut self.mem, Mem::Heap(Vec::new())) {
            let old: Vec<MmapMut> = {
                let mut spares = SPARES.lock().unwrap_or_else(PoisonError::into_inner);
                spares.push(map);
                let mut kept = 0;
                let keep = spares.iter().rev().skip(1).take_while(|m| {
                    kept += m.len();
                    kept <= SPARE_BYTES
                });
                let first_kept = spares.len() - 1 - keep.count();
                spares.drain(..first_kept).collect()
            };
            drop(old);
        }
    }
}

impl<T: Pod> Deref for Pages<T> {
    type Target = [T];

    #[inline]
    fn deref(&self) -> &[T] {
        match &self.mem {
            Mem::Heap(v) => v,
            Mem::Mapped { map, offset, bytes, .. } => bytemuck::cast_slice(&map[*offset..*offset + *bytes]),
        }
    }
}

impl<T: Pod> DerefMut for Pages<T> {
    #[inline]
    fn deref_mut(&mut self) -> &mut [T] {
        match &mut self.mem {
            Mem::Heap(v) => v,
            Mem::Mapped { map, offset, bytes, .. } => bytemuck::cast_slice_mut(&mut map[*offset..*offset + *bytes]),
        }
    }
}

impl<T: Pod> Clone for Pages<T> {
    fn clone(&self) -> Self {
        Self::from_slice(self)
    }
}

impl<T: Pod + PartialEq> PartialEq for Pages<T> {
    fn eq(&self, other: &Self) -> bool {
        **self == **other
    }
}

impl<T: Pod> std::fmt::Debug for Pages<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        // Millions of values: their count, not the values.
        f.debug_struct("Pages").field("len", &self.len()).field("mapped", &self.is_mapped()).finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The tests that map arrays, one at a time (the spare is process-wide).
    static ALONE: Mutex<()> = Mutex::new(());

    /// A dropped mapping is handed to the next array of its size, and an array asked to hold
    /// given values holds them whether its mapping is fresh or the spare (holding the old values).
    #[test]
    fn the_spare_mapping_is_reused_and_refilled() {
        let _alone = ALONE.lock().unwrap_or_else(PoisonError::into_inner);
        let n = HUGE_PAGE / 8 + 11;
        for round in 0..3u32 {
            let mut a = Pages::filled(n, f64::from(round) + 0.5);
            let at = a.as_ptr().addr();
            a.fill(-7.0);
            drop(a);
            let zeros = Pages::<u64>::filled(n, 0);
            assert_eq!(zeros.as_ptr().addr(), at, "the spare is reused");
            assert!(zeros.iter().all(|&v| v == 0), "round {round}");
            drop(zeros);
            // The same bytes as another type.
            let ones = Pages::<u32>::filled(2 * n, 1);
            assert_eq!(ones.as_ptr().addr(), at);
            assert!(ones.iter().all(|&v| v == 1), "round {round}");
            drop(ones);
            let copy = Pages::from_slice(&vec![3.25f64; n]);
            assert!(copy.iter().all(|&v| v.to_bits() == 3.25f64.to_bits()));
            let mut scratch = Pages::<f64>::scratch(n);
            scratch.fill(1.0);
            assert!(scratch.iter().all(|&v| v.to_bits() == 1f64.to_bits()));
        }
    }

    /// The spares of a mapped length `len`.
    fn spares_of(len: usize) -> Vec<usize> {
        let spares = SPARES.lock().unwrap_or_else(PoisonError::into_inner);
        spares.iter().filter(|m| m.len() == len).map(|m| m.as_ptr().addr()).collect()
    }

    /// Several dropped mappings are kept, the latest first handed out, up to `SPARE_BYTES`
    /// beyond the last one (arrays of sizes no other test maps, never written: no memory).
    #[test]
    fn the_last_mappings_are_kept_up_to_a_bound() {
        let _alone = ALONE.lock().unwrap_or_else(PoisonError::into_inner);
        let n = 5 * HUGE_PAGE / 4 + 3;
        let len = (n * 4).next_multiple_of(HUGE_PAGE) + HUGE_PAGE;
        let (a, b) = (Pages::<u32>::scratch(n), Pages::<u32>::scratch(n));
        let (at_a, at_b) = (a.as_ptr().addr(), b.as_ptr().addr());
        drop(a);
        drop(b);
        let (c, d) = (Pages::<u32>::scratch(n), Pages::<u32>::scratch(n));
        assert_eq!((c.as_ptr().addr(), d.as_ptr().addr()), (at_b, at_a), "the latest first");
        assert!(spares_of(len).is_empty());
        drop((c, d));
        // Three of 40 MiB: the last, and one more within the 64 MiB beyond it.
        let big = 40 << 20;
        let arrays: Vec<Pages<u8>> = (0..3).map(|_| Pages::scratch(big)).collect();
        let at: Vec<usize> = arrays.iter().map(|a| a.as_ptr().addr()).collect();
        drop(arrays);
        let kept = spares_of(big + HUGE_PAGE);
        assert_eq!(kept.len(), 2);
        assert!(kept.contains(&at[1]) && kept.contains(&at[2]), "the two dropped last");
        let again: Vec<Pages<u8>> = (0..2).map(|_| Pages::scratch(big)).collect();
        assert_eq!(again.iter().map(|a| a.as_ptr().addr()).collect::<Vec<_>>(), [at[2], at[1]]);
    }

    /// Below a huge page an array is a `Vec`; from one up it is mapped, aligned to 2 MiB, and
    /// holds what it was given, through fill, copy, clone and writes, at sizes around the
    /// threshold (a wrong offset or length fails the reads at the ends).
    #[test]
    fn pages_hold_their_values_on_either_side_of_the_threshold() {
        let _alone = ALONE.lock().unwrap_or_else(PoisonError::into_inner);
        for n in [0, 1, 1000, HUGE_PAGE / 8 - 1, HUGE_PAGE / 8, HUGE_PAGE / 8 + 3, 3 * HUGE_PAGE / 8 + 5] {
            let mut a = Pages::filled(n, f64::INFINITY);
            assert_eq!(a.len(), n);
            assert_eq!(a.is_mapped(), n * 8 >= HUGE_PAGE, "n = {n}");
            if a.is_mapped() {
                assert_eq!(a.as_ptr().addr() % HUGE_PAGE, 0);
            }
            assert!(a.iter().all(|&v| v == f64::INFINITY));
            let zeros = Pages::<u32>::filled(n, 0);
            assert!(zeros.iter().all(|&v| v == 0));
            #[allow(clippy::cast_precision_loss, reason = "small test indices")]
            for (i, v) in a.iter_mut().enumerate() {
                *v = i as f64;
            }
            let b = a.clone();
            assert_eq!(a, b);
            assert_eq!(b.is_mapped(), a.is_mapped());
            let c = Pages::from_slice(&b);
            #[allow(clippy::cast_precision_loss, reason = "small test indices")]
            let expected: Vec<f64> = (0..n).map(|i| i as f64).collect();
            assert_eq!(&c[..], &expected[..]);
            if let Some(last) = a.last_mut() {
                *last = -1.0;
                assert_ne!(a, b);
            }
        }
    }
}
