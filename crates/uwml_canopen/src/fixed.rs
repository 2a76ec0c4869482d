//! A fixed-capacity vector of `Copy` items: the master's outputs never touch the heap.

/// Up to `N` items in place; pushing onto a full vector is refused and counted.
#[derive(Clone, Copy, Debug)]
pub struct FixedVec<T: Copy + Default, const N: usize> {
    items: [T; N],
    len: usize,
    dropped: u32,
}

impl<T: Copy + Default, const N: usize> Default for FixedVec<T, N> {
    fn default() -> Self {
        FixedVec {
            items: [T::default(); N],
            len: 0,
            dropped: 0,
        }
    }
}

impl<T: Copy + Default, const N: usize> FixedVec<T, N> {
    /// Empty.
    pub fn new() -> Self {
        Self::default()
    }
    /// Append; `false` (and the drop counter incremented) when full.
    pub fn push(&mut self, item: T) -> bool {
        if self.len < N {
            self.items[self.len] = item;
            self.len += 1;
            true
        } else {
            self.dropped = self.dropped.saturating_add(1);
            false
        }
    }
    /// The items.
    pub fn as_slice(&self) -> &[T] {
        &self.items[..self.len]
    }
    /// Number of items.
    pub fn len(&self) -> usize {
        self.len
    }
    /// No items.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
    /// Remove all items (the drop counter is kept).
    pub fn clear(&mut self) {
        self.len = 0;
    }
    /// Items refused because the vector was full, since creation.
    pub fn dropped(&self) -> u32 {
        self.dropped
    }
    /// Capacity.
    pub const fn capacity(&self) -> usize {
        N
    }
}
