//! A joint hierarchy: each joint's parent, validated once, with the order in which the joints
//! are composed (every parent before its children) and the depth levels of that order.

use crate::error::{Error, Result};

/// Marks a root in the device's parent table.
pub(crate) const NO_PARENT: u32 = u32::MAX;

/// A joint hierarchy built from a parent list: `parents[j]` is the parent of joint `j`, `None`
/// for a root. Several roots are allowed, and joints may come in any order: the order in which
/// they are composed is worked out once, here, and every result keeps the caller's order.
///
/// ```
/// use vkxform::Skeleton;
/// // Joint 0 is the child of joint 2; joints 1 and 2 are roots.
/// let s = Skeleton::new(&[Some(2), None, None])?;
/// assert_eq!(s.len(), 3);
/// assert_eq!(s.order(), &[1, 2, 0]);
/// # Ok::<(), vkxform::Error>(())
/// ```
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Skeleton {
    parents: Vec<Option<usize>>,
    /// `parents` for the device: the parent's index, [`NO_PARENT`] for roots.
    table: Vec<u32>,
    /// Joints by depth, then by index: parents always come first.
    order: Vec<u32>,
    /// Start of each depth level in `order`, then `order.len()`.
    levels: Vec<u32>,
}

impl Skeleton {
    /// Validates `parents` and works out the composition order.
    ///
    /// Errors ([`Error::InvalidInput`] on `parents`, with the joint's index): a parent index
    /// past the last joint, a joint that is its own parent, a joint that is its own ancestor
    /// (a cycle; the lowest joint on the cycle is named), or more joints than `u32` can index.
    pub fn new(parents: &[Option<usize>]) -> Result<Skeleton> {
        let n = parents.len();
        if u32::try_from(n).map_or(true, |n| n == NO_PARENT) {
            return Err(Error::invalid(
                "parents",
                None,
                format!("{n} joints are more than a u32 index can name"),
            ));
        }
        for (j, p) in parents.iter().enumerate() {
            match *p {
                Some(p) if p >= n => {
                    return Err(Error::invalid(
                        "parents",
                        Some(j),
                        format!("parent {p} is out of range for {n} joints"),
                    ))
                }
                Some(p) if p == j => {
                    return Err(Error::invalid("parents", Some(j), "joint is its own parent"))
                }
                _ => {}
            }
        }
        let depth = depths(parents)?;
        let levels_n = depth.iter().max().map_or(0, |d| *d as usize + 1);
        // Counting sort by depth keeps joints of one depth in index order.
        let mut starts = vec![0u32; levels_n + 1];
        for d in &depth {
            starts[*d as usize + 1] += 1;
        }
        for l in 0..levels_n {
            starts[l + 1] += starts[l];
        }
        let mut next = starts.clone();
        let mut order = vec![0u32; n];
        for (j, d) in depth.iter().enumerate() {
            let at = &mut next[*d as usize];
            order[*at as usize] = j as u32;
            *at += 1;
        }
        Ok(Skeleton {
            parents: parents.to_vec(),
            table: parents
                .iter()
                .map(|p| p.map_or(NO_PARENT, |p| p as u32))
                .collect(),
            order,
            levels: starts,
        })
    }

    /// Number of joints.
    pub fn len(&self) -> usize {
        self.parents.len()
    }

    /// Whether there are no joints.
    pub fn is_empty(&self) -> bool {
        self.parents.is_empty()
    }

    /// The parent of every joint, as given (`None` for roots).
    pub fn parents(&self) -> &[Option<usize>] {
        &self.parents
    }

    /// The parent of joint `j` (`None` for a root or a joint past the end).
    pub fn parent(&self, j: usize) -> Option<usize> {
        self.parents.get(j).copied().flatten()
    }

    /// The joints in the order they are composed: by depth (roots first), then by index, so
    /// every parent comes before its children.
    pub fn order(&self) -> &[u32] {
        &self.order
    }

    /// Number of depth levels (1 when every joint is a root, 0 for no joints).
    pub fn depth(&self) -> usize {
        self.levels.len().saturating_sub(1)
    }

    /// The joints of depth `level`, a range of [`Skeleton::order`].
    pub fn level(&self, level: usize) -> Option<&[u32]> {
        let (a, b) = (*self.levels.get(level)?, *self.levels.get(level + 1)?);
        Some(&self.order[a as usize..b as usize])
    }

    /// The device's parent table ([`NO_PARENT`] for roots).
    pub(crate) fn table(&self) -> &[u32] {
        &self.table
    }

    /// Start of each level in [`Skeleton::order`], then its length.
    pub(crate) fn level_starts(&self) -> &[u32] {
        &self.levels
    }
}

/// The depth of every joint (roots 0), or the error naming the lowest joint on a cycle.
fn depths(parents: &[Option<usize>]) -> Result<Vec<u32>> {
    const UNKNOWN: u32 = u32::MAX;
    let mut depth = vec![UNKNOWN; parents.len()];
    // Walks up from each joint until a joint of known depth (or a root), then assigns the
    // depths on the way back down. A joint met twice on one walk is on a cycle.
    let mut path: Vec<usize> = Vec::new();
    let mut on_path = vec![false; parents.len()];
    for start in 0..parents.len() {
        let mut j = start;
        let base = loop {
            if depth[j] != UNKNOWN {
                break depth[j] + 1;
            }
            if on_path[j] {
                let at = path.iter().position(|&p| p == j).unwrap_or(0);
                let cycle = &path[at..];
                let lowest = cycle.iter().copied().min().unwrap_or(j);
                let shown: Vec<String> = cycle.iter().chain([&j]).map(|c| c.to_string()).collect();
                return Err(Error::invalid(
                    "parents",
                    Some(lowest),
                    format!("joint is its own ancestor (cycle {})", shown.join(" -> ")),
                ));
            }
            on_path[j] = true;
            path.push(j);
            match parents[j] {
                Some(p) => j = p,
                None => break 0,
            }
        };
        // `path` runs from `start` up to the topmost joint whose depth was unknown.
        for (d, &p) in (base..).zip(path.iter().rev()) {
            depth[p] = d;
            on_path[p] = false;
        }
        path.clear();
    }
    Ok(depth)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::test_parts as parts;

    #[test]
    fn orders_parents_first_in_any_input_order() {
        // Two roots: 4 -> 0 -> 3 and 5 -> 2 -> 1.
        let s = Skeleton::new(&[Some(4), Some(2), Some(5), Some(0), None, None]).unwrap();
        assert_eq!(s.order(), &[4, 5, 0, 2, 1, 3]);
        assert_eq!(s.depth(), 3);
        assert_eq!(s.level(0).unwrap(), &[4, 5]);
        assert_eq!(s.level(1).unwrap(), &[0, 2]);
        assert_eq!(s.level(2).unwrap(), &[1, 3]);
        assert!(s.level(3).is_none());
        assert_eq!(s.table(), &[4, 2, 5, 0, NO_PARENT, NO_PARENT]);
        let seen: Vec<usize> = s.order().iter().map(|&j| j as usize).collect();
        for (k, &j) in seen.iter().enumerate() {
            if let Some(p) = s.parent(j) {
                assert!(seen[..k].contains(&p), "joint {j} before its parent {p}");
            }
        }
    }

    #[test]
    fn empty_and_flat() {
        let s = Skeleton::new(&[]).unwrap();
        assert!(s.is_empty() && s.depth() == 0 && s.order().is_empty());
        let s = Skeleton::new(&[None, None, None]).unwrap();
        assert_eq!((s.depth(), s.order()), (1, &[0u32, 1, 2][..]));
    }

    #[test]
    fn long_chain_in_reverse_order() {
        let n = 10_000;
        let parents: Vec<Option<usize>> = (0..n).map(|j| (j + 1 < n).then_some(j + 1)).collect();
        let s = Skeleton::new(&parents).unwrap();
        assert_eq!(s.depth(), n);
        assert_eq!(s.order()[0] as usize, n - 1);
        assert_eq!(s.order()[n - 1], 0);
    }

    #[test]
    fn rejects_bad_parents_naming_the_joint() {
        let (a, i, r) = parts(Skeleton::new(&[None, Some(0), Some(3)]).unwrap_err());
        assert_eq!((a.as_str(), i), ("parents", Some(2)));
        assert!(r.contains("out of range for 3 joints"), "{r}");
        let (_, i, r) = parts(Skeleton::new(&[None, Some(1)]).unwrap_err());
        assert_eq!(i, Some(1));
        assert!(r.contains("own parent"), "{r}");
        // 3 -> 4 -> 2 -> 3 is a cycle; 0 and 1 are fine.
        let (_, i, r) = parts(Skeleton::new(&[None, Some(0), Some(3), Some(4), Some(2)]).unwrap_err());
        assert_eq!(i, Some(2));
        assert!(r.contains("cycle"), "{r}");
        // A joint that hangs below a cycle names the cycle, not itself.
        let (_, i, _) = parts(Skeleton::new(&[Some(1), Some(2), Some(1)]).unwrap_err());
        assert_eq!(i, Some(1));
    }
}
