//! Recorded input windows ("test vectors") for on-device regression runs.
//!
//! The firmware embeds a few real samples next to the model and replays them step by step, so the
//! host can check the device's spike counts bit for bit. The encoding is tiny and zero-copy:
//!
//! ```text
//! magic   b"PSVW"            4 bytes
//! version u8 = 1
//! count   u16 LE             number of windows
//! window: task u8, label u16 LE, seed u32 LE, n_steps u16 LE,
//!         then per step: n_active u8, n_active × channel u8 (ascending, < 256)
//! ```

/// Why a vector file was rejected.
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum VectorError {
    /// The file does not start with `PSVW`.
    BadMagic,
    /// A version this build does not read.
    UnsupportedVersion(u8),
    /// The bytes end inside a record.
    Truncated,
    /// Channels of a step are not strictly ascending.
    Unsorted,
}

impl core::fmt::Display for VectorError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            VectorError::BadMagic => f.write_str("not a psnn vector file (bad magic)"),
            VectorError::UnsupportedVersion(v) => {
                write!(f, "vector file version {v} is not supported")
            }
            VectorError::Truncated => f.write_str("vector file is truncated"),
            VectorError::Unsorted => f.write_str("vector file has unsorted channels in a step"),
        }
    }
}

impl core::error::Error for VectorError {}

/// Magic bytes of a vector file.
pub const MAGIC: [u8; 4] = *b"PSVW";
/// The version this build writes and reads.
pub const VERSION: u8 = 1;

fn take<'a>(bytes: &mut &'a [u8], n: usize) -> Result<&'a [u8], VectorError> {
    if bytes.len() < n {
        return Err(VectorError::Truncated);
    }
    let (head, tail) = bytes.split_at(n);
    *bytes = tail;
    Ok(head)
}

fn u8_(bytes: &mut &[u8]) -> Result<u8, VectorError> {
    Ok(take(bytes, 1)?[0])
}

fn u16_(bytes: &mut &[u8]) -> Result<u16, VectorError> {
    let b = take(bytes, 2)?;
    Ok(u16::from_le_bytes([b[0], b[1]]))
}

fn u32_(bytes: &mut &[u8]) -> Result<u32, VectorError> {
    let b = take(bytes, 4)?;
    Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
}

/// A parsed vector file: iterate its windows.
#[derive(Clone, Copy, Debug)]
pub struct Vectors<'a> {
    count: u16,
    body: &'a [u8],
}

impl<'a> Vectors<'a> {
    /// Check the header and every window, without copying.
    pub fn parse(bytes: &'a [u8]) -> Result<Self, VectorError> {
        let mut rest = bytes;
        if take(&mut rest, 4)? != MAGIC {
            return Err(VectorError::BadMagic);
        }
        let version = u8_(&mut rest)?;
        if version != VERSION {
            return Err(VectorError::UnsupportedVersion(version));
        }
        let count = u16_(&mut rest)?;
        let body = rest;
        // Validate everything up front so iteration cannot fail.
        let mut check = body;
        for _ in 0..count {
            let w = Window::read(&mut check)?;
            for t in 0..w.n_steps() {
                let ch = w.step(t);
                if ch.windows(2).any(|p| p[0] >= p[1]) {
                    return Err(VectorError::Unsorted);
                }
            }
        }
        Ok(Self { count, body })
    }

    /// Number of windows.
    pub fn len(&self) -> usize {
        self.count as usize
    }

    /// Whether the file holds no window.
    pub fn is_empty(&self) -> bool {
        self.count == 0
    }

    /// The windows in file order.
    pub fn iter(&self) -> impl Iterator<Item = Window<'a>> + 'a {
        let mut rest = self.body;
        (0..self.count).map_while(move |_| Window::read(&mut rest).ok())
    }
}

/// One recorded window: its task, label, the seed to replay it with, and its steps.
#[derive(Clone, Copy, Debug)]
pub struct Window<'a> {
    /// Task (head) index.
    pub task: u8,
    /// True label.
    pub label: u16,
    /// PRNG seed for the stochastic replay.
    pub seed: u32,
    steps: &'a [u8],
    n_steps: u16,
}

impl<'a> Window<'a> {
    fn read(bytes: &mut &'a [u8]) -> Result<Self, VectorError> {
        let task = u8_(bytes)?;
        let label = u16_(bytes)?;
        let seed = u32_(bytes)?;
        let n_steps = u16_(bytes)?;
        let start = *bytes;
        let mut len = 0usize;
        for _ in 0..n_steps {
            let n = u8_(bytes)? as usize;
            take(bytes, n)?;
            len += 1 + n;
        }
        Ok(Self {
            task,
            label,
            seed,
            steps: &start[..len],
            n_steps,
        })
    }

    /// Number of timesteps.
    pub fn n_steps(&self) -> usize {
        self.n_steps as usize
    }

    /// Active channels of step `t` (empty past the end). Linear in `t`: use [`Self::steps`] to replay.
    pub fn step(&self, t: usize) -> &'a [u8] {
        self.steps().nth(t).unwrap_or(&[])
    }

    /// The steps in order, each the ascending list of active channels.
    pub fn steps(&self) -> impl Iterator<Item = &'a [u8]> + 'a {
        let mut rest = self.steps;
        core::iter::from_fn(move || {
            let (&n, tail) = rest.split_first()?;
            let n = n as usize;
            let ch = tail.get(..n)?;
            rest = tail.get(n..)?;
            Some(ch)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn file() -> std::vec::Vec<u8> {
        let mut v = std::vec::Vec::new();
        v.extend_from_slice(&MAGIC);
        v.push(VERSION);
        v.extend_from_slice(&2u16.to_le_bytes());
        // window 0: task 1, label 7, seed 42, 2 steps: [3, 9], []
        v.push(1);
        v.extend_from_slice(&7u16.to_le_bytes());
        v.extend_from_slice(&42u32.to_le_bytes());
        v.extend_from_slice(&2u16.to_le_bytes());
        v.extend_from_slice(&[2, 3, 9, 0]);
        // window 1: task 0, label 0, seed 1, 1 step: [155]
        v.push(0);
        v.extend_from_slice(&0u16.to_le_bytes());
        v.extend_from_slice(&1u32.to_le_bytes());
        v.extend_from_slice(&1u16.to_le_bytes());
        v.extend_from_slice(&[1, 155]);
        v
    }

    #[test]
    fn reads_known_file() {
        let f = file();
        let vs = Vectors::parse(&f).unwrap();
        assert_eq!(vs.len(), 2);
        let w: std::vec::Vec<_> = vs.iter().collect();
        assert_eq!(
            (w[0].task, w[0].label, w[0].seed, w[0].n_steps()),
            (1, 7, 42, 2)
        );
        assert_eq!(
            w[0].steps().collect::<std::vec::Vec<_>>(),
            [&[3u8, 9][..], &[][..]]
        );
        assert_eq!(w[1].step(0), &[155]);
    }

    #[test]
    fn every_truncation_is_an_error() {
        let f = file();
        for n in 0..f.len() {
            assert!(Vectors::parse(&f[..n]).is_err(), "prefix {n} accepted");
        }
    }

    #[test]
    fn rejects_foreign_and_unsorted() {
        let mut f = file();
        f[0] = b'X';
        assert_eq!(Vectors::parse(&f).unwrap_err(), VectorError::BadMagic);
        let mut f = file();
        f[4] = 9;
        assert_eq!(
            Vectors::parse(&f).unwrap_err(),
            VectorError::UnsupportedVersion(9)
        );
        let mut f = file();
        // Swap window 0's first step "3, 9" into "9, 3" (the first byte 9 in the file).
        let i = f.iter().position(|&b| b == 9).unwrap();
        f.swap(i - 1, i);
        assert_eq!(Vectors::parse(&f).unwrap_err(), VectorError::Unsorted);
    }
}
