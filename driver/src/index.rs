//! The input indices of the integrated particles.
//!
//! A run integrates either every particle of its initial condition (the common case: then
//! the index is the identity and is kept as a count, not as 8 bytes per particle) or a
//! subset (the momentum carriers and the particles that diagnostics follow, in input order).
//! Outputs use it to write `index.npy` and the VTK `index` array, checkpoints to check that a
//! resume has the same particles.

/// Ascending input indices of the integrated particles. The form is canonical: a list that
/// is `0, 1, …, n − 1` is always [`InputIndex::All`], so `==` compares the particle sets.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum InputIndex {
    /// Every particle, `0..n`.
    All(usize),
    /// A subset, ascending; never the identity.
    Subset(Vec<usize>),
}

impl InputIndex {
    /// The canonical form of `idx`.
    pub fn from_vec(idx: Vec<usize>) -> Self {
        if idx.iter().enumerate().all(|(i, &b)| i == b) {
            InputIndex::All(idx.len())
        } else {
            InputIndex::Subset(idx)
        }
    }

    /// The number of integrated particles.
    pub fn len(&self) -> usize {
        match self {
            InputIndex::All(n) => *n,
            InputIndex::Subset(v) => v.len(),
        }
    }

    /// The input index of integrated particle `i` (`i < len()`).
    pub fn get(&self, i: usize) -> usize {
        match self {
            InputIndex::All(_) => i,
            InputIndex::Subset(v) => v[i],
        }
    }

    /// The input indices in order.
    pub fn iter(&self) -> impl Iterator<Item = usize> + '_ {
        (0..self.len()).map(move |i| self.get(i))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_identity_is_kept_as_a_count_and_compares_by_content() {
        let all = InputIndex::from_vec((0..5).collect());
        assert_eq!(all, InputIndex::All(5));
        assert_eq!(all.iter().collect::<Vec<_>>(), vec![0, 1, 2, 3, 4]);
        let some = InputIndex::from_vec(vec![0, 2, 7]);
        assert_eq!(some.len(), 3);
        assert_eq!(some.get(2), 7);
        assert_ne!(some, InputIndex::from_vec(vec![0, 1, 2]));
        assert_eq!(InputIndex::from_vec(vec![]), InputIndex::All(0));
        // A prefix of the identity is the identity of a smaller run.
        assert_eq!(InputIndex::from_vec(vec![0, 1]), InputIndex::All(2));
    }
}
