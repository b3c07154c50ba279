//! Input spike windows: the active channels of each timestep, as index lists or bitsets.

/// A window of input spikes: for each timestep, the active channels in ascending order.
pub trait Window {
    /// Number of timesteps.
    fn steps(&self) -> usize;
    /// Active channels at step `t` (ascending, no duplicates); empty beyond the end.
    fn active(&self, t: usize) -> &[u16];
}

impl Window for [&[u16]] {
    fn steps(&self) -> usize {
        self.len()
    }
    fn active(&self, t: usize) -> &[u16] {
        self.get(t).copied().unwrap_or(&[])
    }
}

impl<const N: usize> Window for [&[u16]; N] {
    fn steps(&self) -> usize {
        N
    }
    fn active(&self, t: usize) -> &[u16] {
        self.get(t).copied().unwrap_or(&[])
    }
}

/// A compressed-sparse-row window borrowed from flash or a buffer: step `t`'s channels are
/// `indices[offsets[t]..offsets[t + 1]]` (`offsets.len() = steps + 1`).
#[derive(Debug, Clone, Copy)]
pub struct CsrWindow<'a> {
    /// Row offsets into `indices`, non-decreasing.
    pub offsets: &'a [u32],
    /// Active channel indices, ascending within each step.
    pub indices: &'a [u16],
}

impl Window for CsrWindow<'_> {
    fn steps(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }
    fn active(&self, t: usize) -> &[u16] {
        let lo = self.offsets.get(t).map_or(0, |&o| o as usize);
        let hi = self.offsets.get(t + 1).map_or(0, |&o| o as usize);
        self.indices.get(lo..hi).unwrap_or(&[])
    }
}

/// Ascending iterator over the set bits of a bitset (`bit j` = word `j / 32`, bit `j % 32`).
#[derive(Debug, Clone)]
pub struct BitIter<'a> {
    words: &'a [u32],
    base: usize,
    cur: u32,
}

impl<'a> BitIter<'a> {
    /// Iterate the set bits of `words`.
    #[must_use]
    pub fn new(words: &'a [u32]) -> Self {
        let (cur, words) = match words.split_first() {
            Some((&w, rest)) => (w, rest),
            None => (0, words),
        };
        BitIter {
            words,
            base: 0,
            cur,
        }
    }
}

impl Iterator for BitIter<'_> {
    type Item = usize;
    #[inline]
    fn next(&mut self) -> Option<usize> {
        while self.cur == 0 {
            let (&w, rest) = self.words.split_first()?;
            self.words = rest;
            self.cur = w;
            self.base += 32;
        }
        let bit = self.cur.trailing_zeros() as usize;
        self.cur &= self.cur - 1;
        Some(self.base + bit)
    }
}
