//! Grids over two axes and their deterministic slicing into shards (`--shard K/N`), so that a
//! basin, an atlas or a sweep can run as N independent jobs (e.g. a SLURM job array) and be
//! merged into exactly the unsharded result.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::checkpoint::Provenance;

/// A shard `K/N` (1 <= K <= N): the items whose index `i` satisfies `i % N == K - 1`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// Which shard, 1-based.
    pub k: usize,
    /// How many shards.
    pub n: usize,
}

/// A malformed shard specification.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("shard `{text}`: expected K/N with 1 <= K <= N (e.g. 2/3)")]
pub struct ShardError {
    /// The text given.
    pub text: String,
}

impl Shard {
    /// Parse `K/N`.
    pub fn parse(text: &str) -> Result<Shard, ShardError> {
        let err = || ShardError {
            text: text.to_string(),
        };
        let (k, n) = text.split_once('/').ok_or_else(err)?;
        let k: usize = k.trim().parse().map_err(|_| err())?;
        let n: usize = n.trim().parse().map_err(|_| err())?;
        if n == 0 || k == 0 || k > n {
            return Err(err());
        }
        Ok(Shard { k, n })
    }

    /// Whether item `index` belongs to this shard.
    pub fn owns(&self, index: usize) -> bool {
        index % self.n == self.k - 1
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.k, self.n)
    }
}

/// Evenly spaced values from `lo` to `hi` inclusive (`n = 1`: the midpoint), computed the same
/// way everywhere so that every run of a grid sees bit-identical values.
pub fn linspace(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    (0..n).map(|i| linspace_at(lo, hi, n, i)).collect()
}

/// The `i`-th of [`linspace`]`(lo, hi, n)`, bit for bit, without the others.
pub fn linspace_at(lo: f64, hi: f64, n: usize, i: usize) -> f64 {
    match n {
        1 => 0.5 * (lo + hi),
        _ => lo + (hi - lo) * (i as f64) / ((n - 1) as f64),
    }
}

/// A grid result that comes in shards ([`crate::basin::Basin`], [`crate::atlas::Atlas`]):
/// what [`merge_labelled`] needs to join the shards into the unsharded result, the one merge
/// of every kind of grid.
pub trait ShardedGrid: Sized {
    /// One grid point's result.
    type Item;
    /// What an item is called in messages (`cell`, `point`).
    const ITEM: &'static str;
    /// What a part of another run differs in, in messages (`grid`, ...).
    const WHAT: &'static str;

    /// The shard held (`None`: the whole grid).
    fn shard(&self) -> Option<Shard>;
    /// Which run computed it, if known.
    fn provenance(&self) -> &Option<Provenance>;
    /// Whether `other` is a part of the same grid (specification, axes, ...).
    fn same_grid(&self, other: &Self) -> bool;
    /// Whether the grid itself is sound (checked on the first part before merging): a basin's
    /// specification is validated; other grids have nothing to check.
    fn check(&self) -> Result<(), crate::basin::BasinError> {
        Ok(())
    }
    /// Number of grid points.
    fn len(&self) -> usize;
    /// Whether the grid has no points.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// An item's row-major index, row, column and values `(index, i, j, a, b)`.
    fn coords(item: &Self::Item) -> (usize, usize, usize, f64, f64);
    /// Whether `item` is a grid point of this grid owned by `shard`.
    fn fits(&self, item: &Self::Item, shard: Shard) -> bool;
    /// The items, taken out.
    fn take_items(&mut self) -> Vec<Self::Item>;
    /// The unsharded grid with these items (sorted by index).
    fn whole(self, items: Vec<Self::Item>) -> Self;
}

/// Why shards do not merge. The `part` fields are the labels of the parts given to
/// [`merge_labelled`] (e.g. their directories).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum MergeError {
    /// No parts.
    #[error("nothing to merge")]
    Empty,
    /// The first part's grid is not sound.
    #[error("{part}: {source}")]
    Unsound {
        /// The part.
        part: String,
        /// What is wrong.
        #[source]
        source: Box<crate::basin::BasinError>,
    },
    /// A part of another grid than the first's.
    #[error("{part}: another {what} than {first}'s")]
    OtherGrid {
        /// The part.
        part: String,
        /// What differs.
        what: &'static str,
        /// The first part.
        first: String,
    },
    /// A part of another run than the first's.
    #[error("{part}: from another run (spec {spec}) than {first} (spec {first_spec})")]
    OtherRun {
        /// The part.
        part: String,
        /// Its run (`kind spec`, or `unknown`).
        spec: String,
        /// The first part.
        first: String,
        /// The first part's run.
        first_spec: String,
    },
    /// A part whose shard does not fit the first's shard count.
    #[error("{part}: shard {shard} where {first} is one of {n}")]
    ShardCount {
        /// The part.
        part: String,
        /// Its shard, as text.
        shard: String,
        /// The first part.
        first: String,
        /// The first part's shard count.
        n: usize,
    },
    /// A shard given twice.
    #[error("{part}: shard {shard} given twice (also {other})")]
    Twice {
        /// The part.
        part: String,
        /// The shard.
        shard: Shard,
        /// The other part holding it.
        other: String,
    },
    /// An item that is not a grid point of its part's shard.
    #[error(
        "{part}: {item} {index} ({i}, {j}) at ({a}, {b}) is not a grid point of shard {shard}"
    )]
    Stray {
        /// The part.
        part: String,
        /// What the item is called.
        item: &'static str,
        /// Its index.
        index: usize,
        /// Its row.
        i: usize,
        /// Its column.
        j: usize,
        /// Its first value.
        a: f64,
        /// Its second value.
        b: f64,
        /// The part's shard.
        shard: Shard,
    },
    /// A shard missing.
    #[error("shard {k}/{n} is missing")]
    Missing {
        /// Which.
        k: usize,
        /// Of how many.
        n: usize,
    },
    /// The items do not cover the grid exactly once.
    #[error("the shards do not cover the grid exactly once")]
    Coverage,
}

/// Join shards into the unsharded grid, the label of the offending part named in every
/// refusal. Checked: the first part's grid sound, the same grid and provenance (the same run)
/// in every part, the same shard count, each shard once and none missing, each item a grid
/// point of its own shard, and every grid point exactly once.
pub fn merge_labelled<G: ShardedGrid>(mut parts: Vec<(String, G)>) -> Result<G, MergeError> {
    let first_label = parts.first().ok_or(MergeError::Empty)?.0.clone();
    parts[0].1.check().map_err(|e| MergeError::Unsound {
        part: first_label.clone(),
        source: Box::new(e),
    })?;
    let taken: Vec<Vec<G::Item>> = parts.iter_mut().map(|(_, p)| p.take_items()).collect();
    let first = &parts[0].1;
    let n = first.shard().map_or(1, |s| s.n);
    let run = |q: &Option<Provenance>| {
        q.as_ref()
            .map_or("unknown".to_string(), |q| format!("{} {}", q.kind, q.spec))
    };
    let mut seen: BTreeMap<usize, String> = BTreeMap::new();
    let mut items = Vec::new();
    for ((label, p), mine) in parts.iter().zip(taken) {
        let part = label.clone();
        if !p.same_grid(first) {
            return Err(MergeError::OtherGrid {
                part,
                what: G::WHAT,
                first: first_label,
            });
        }
        if p.provenance() != first.provenance() {
            return Err(MergeError::OtherRun {
                part,
                spec: run(p.provenance()),
                first: first_label,
                first_spec: run(first.provenance()),
            });
        }
        let shard = match p.shard() {
            Some(s) if s.n == n && (1..=n).contains(&s.k) => s,
            None if n == 1 => Shard { k: 1, n: 1 },
            other => {
                return Err(MergeError::ShardCount {
                    part,
                    shard: other.map_or("none (a whole grid)".into(), |s| s.to_string()),
                    first: first_label,
                    n,
                })
            }
        };
        if let Some(other) = seen.get(&shard.k) {
            return Err(MergeError::Twice {
                part,
                shard,
                other: other.clone(),
            });
        }
        seen.insert(shard.k, label.clone());
        if let Some(q) = mine.iter().find(|q| !first.fits(q, shard)) {
            let (index, i, j, a, b) = G::coords(q);
            return Err(MergeError::Stray {
                part,
                item: G::ITEM,
                index,
                i,
                j,
                a,
                b,
                shard,
            });
        }
        items.extend(mine);
    }
    if let Some(k) = (1..=n).find(|k| !seen.contains_key(k)) {
        return Err(MergeError::Missing { k, n });
    }
    items.sort_by_key(|q| G::coords(q).0);
    let complete =
        items.len() == first.len() && items.iter().enumerate().all(|(i, q)| G::coords(q).0 == i);
    if !complete {
        return Err(MergeError::Coverage);
    }
    let (_, first) = parts.swap_remove(0);
    Ok(first.whole(items))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_partition_the_indices() {
        let shards: Vec<Shard> = (1..=3)
            .map(|k| Shard::parse(&format!("{k}/3")).unwrap())
            .collect();
        for i in 0..100 {
            assert_eq!(shards.iter().filter(|s| s.owns(i)).count(), 1);
        }
        assert!(Shard::parse("0/3").is_err());
        assert!(Shard::parse("4/3").is_err());
        assert!(Shard::parse("1-3").is_err());
        assert_eq!(linspace(0.0, 1.0, 3), vec![0.0, 0.5, 1.0]);
    }

    /// A part whose basin specification is not sound is refused by name, its reason the
    /// validation's error.
    #[test]
    fn an_unsound_first_part_is_refused_with_its_reason() {
        use crate::basin::{Basin, BasinError, BasinSpec};
        let b = Basin {
            spec: BasinSpec {
                axes: [0, 1],
                lo: [0.0, 0.0],
                hi: [1.0, 1.0],
                n: [0, 2],
                max_steps: 1,
                tol: 1e-3,
            },
            names: vec!["a".into(), "b".into()],
            z_star: vec![0.0, 0.0],
            shard: None,
            provenance: None,
            cells: vec![],
        };
        let e = merge_labelled(vec![("dir1".to_string(), b)]).unwrap_err();
        assert!(
            matches!(&e, MergeError::Unsound { part, source }
                if part == "dir1" && matches!(**source, BasinError::Points { axis: 0, n: 0 })),
            "{e:?}"
        );
        assert_eq!(
            e.to_string(),
            "dir1: invalid basin specification: 0 grid points on axis 0"
        );
    }
}
