//! The quaternion filter's recent attitudes, for fixes that lag the gyro.

use nalgebra::UnitQuaternion;

/// The filter's ring length.
const HISTORY_LEN: usize = 512;

/// Fixed ring of the latest `N` `(time, attitude)` pairs: a push is one store, no
/// allocation.
#[derive(Clone, Debug)]
pub(super) struct History<const N: usize = HISTORY_LEN> {
    entries: Box<[(u64, UnitQuaternion<f64>)]>,
    /// Index of the oldest entry.
    start: usize,
    len: usize,
}

impl<const N: usize> History<N> {
    pub(super) fn new() -> Self {
        Self {
            entries: vec![(0, UnitQuaternion::identity()); N].into_boxed_slice(),
            start: 0,
            len: 0,
        }
    }

    pub(super) fn clear(&mut self) {
        self.len = 0;
    }

    pub(super) fn push(&mut self, entry: (u64, UnitQuaternion<f64>)) {
        let end = (self.start + self.len) % N;
        self.entries[end] = entry;
        if self.len == N {
            self.start = (self.start + 1) % N;
        } else {
            self.len += 1;
        }
    }

    /// The `i`-th entry, oldest first.
    pub(super) fn get(&self, i: usize) -> Option<(u64, UnitQuaternion<f64>)> {
        (i < self.len).then(|| self.entries[(self.start + i) % N])
    }

    pub(super) fn back(&self) -> Option<(u64, UnitQuaternion<f64>)> {
        self.len.checked_sub(1).and_then(|i| self.get(i))
    }

    /// Number of entries with time ≤ `t_ns` (times increase along the ring).
    pub(super) fn count_at_or_before(&self, t_ns: u64) -> usize {
        let (mut lo, mut hi) = (0, self.len);
        while lo < hi {
            let mid = usize::midpoint(lo, hi);
            if self.entries[(self.start + mid) % N].0 <= t_ns {
                lo = mid + 1;
            } else {
                hi = mid;
            }
        }
        lo
    }
}

/// Signed difference in seconds (times are far below 2⁶³ ns, 292 years).
pub(super) fn secs_between(later_ns: u64, earlier_ns: u64) -> f64 {
    later_ns.wrapping_sub(earlier_ns).cast_signed() as f64 * 1e-9
}
