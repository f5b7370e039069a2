//! The uniform grid every solver sorts its particles into: a stable sort by cell key and the
//! tables of where each cell's particles start and end. The GPU path builds the same tables
//! with `shaders/cell_keys.wgsl`, the radix sort and `shaders/cell_ranges.wgsl` (and uses
//! [`sort_permutation`] and [`cell_ranges`] for its static walls); the CPU reference and the
//! thesis formulation use [`sort_by_cell`]. Same keys, same stable order, so all three visit
//! neighbours in the same sequence.

/// Cell tables for one particle set, sorted by cell key (the GPU's layout, built for it
/// here for the walls).
#[derive(Clone, Debug, Default)]
pub struct CellTable {
    /// First sorted index of each cell.
    pub start: Vec<u32>,
    /// One past the last sorted index of each cell (start == end: empty).
    pub end: Vec<u32>,
}

/// Stable sort permutation of `keys`: `perm[i]` is the original index placed at i.
pub fn sort_permutation(keys: &[u32]) -> Vec<u32> {
    let mut perm: Vec<u32> = (0..keys.len() as u32).collect();
    perm.sort_by_key(|&i| keys[i as usize]);
    perm
}

/// Builds start/end tables from keys that are already sorted (`cell_ranges.wgsl`).
pub fn cell_ranges(sorted_keys: &[u32], n_cells: usize, table: &mut CellTable) {
    table.start.clear();
    table.start.resize(n_cells, 0);
    table.end.clear();
    table.end.resize(n_cells, 0);
    for (i, &k) in sorted_keys.iter().enumerate() {
        if i == 0 || sorted_keys[i - 1] != k {
            table.start[k as usize] = i as u32;
        }
        if i + 1 == sorted_keys.len() || sorted_keys[i + 1] != k {
            table.end[k as usize] = i as u32 + 1;
        }
    }
}

/// The CPU's cell table: cell c holds the sorted indices `first[c]..first[c + 1]`, so a run
/// of cells with consecutive keys is one range `first[a]..first[b + 1]`.
#[derive(Clone, Debug, Default)]
pub struct CellIndex {
    /// Number of particles in cells with a smaller key; `n_cells + 1` entries.
    pub first: Vec<u32>,
}

/// Counting sort by cell key (the CPU's radix sort + `cell_ranges`): fills `perm` with the
/// same stable permutation as [`sort_permutation`] (`perm[i]` = original index placed at
/// i) and `cells` with the cell table of the sorted order. Reuses both buffers.
pub fn sort_by_cell(keys: &[u32], n_cells: usize, perm: &mut Vec<u32>, cells: &mut CellIndex) {
    let first = &mut cells.first;
    first.clear();
    first.resize(n_cells + 1, 0);
    for &k in keys {
        first[k as usize + 1] += 1;
    }
    for c in 0..n_cells {
        first[c + 1] += first[c];
    }
    // Scatter in original order: stable. `next[c]` is the next free slot of cell c.
    perm.clear();
    perm.resize(keys.len(), 0);
    let mut next: Vec<u32> = first[..n_cells].to_vec();
    for (i, &k) in keys.iter().enumerate() {
        let slot = &mut next[k as usize];
        perm[*slot as usize] = i as u32;
        *slot += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The counting sort gives the stable permutation and the cell table of the sort.
    #[test]
    fn counting_sort_matches_stable_sort() {
        let keys: Vec<u32> = (0..1000u32).map(|i| (i.wrapping_mul(2_654_435_761) >> 7) % 37).collect();
        let (mut perm, mut cells) = (Vec::new(), CellIndex::default());
        sort_by_cell(&keys, 40, &mut perm, &mut cells);
        assert_eq!(perm, sort_permutation(&keys));
        let sorted: Vec<u32> = perm.iter().map(|&k| keys[k as usize]).collect();
        let mut table = CellTable::default();
        cell_ranges(&sorted, 40, &mut table);
        for c in 0..40 {
            let (lo, hi) = (cells.first[c], cells.first[c + 1]);
            if lo < hi {
                assert_eq!((table.start[c], table.end[c]), (lo, hi), "cell {c}");
            } else {
                assert_eq!(table.start[c], table.end[c], "cell {c}");
            }
        }
    }
}
