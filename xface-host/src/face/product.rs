//! The fused product of the linear regions, laid out to stream.
//!
//! The rows the product moves, ordered by the weight groups that touch them, are cut into
//! blocks of [`LANES`] rows. Each block stores, for every weight group that touches it, the group and its
//! [`LANES`] weights (zero where the group misses a row), and its rows' rest positions by
//! component. A frame sums `weight · displacement` over a block's groups in registers, one lane
//! per row, and writes each row once: no reset pass, no scattered read-modify-write, a loop the
//! compiler turns into SIMD (AVX2 where the CPU has it, chosen at run time).
//!
//! Finite output is guaranteed without looking at every vertex: a row moves at most
//! `max |displacement| · Σ|weight|` from a finite rest, so when the frame's largest group
//! displacement is under [`FusedProduct::finite_limit`] every row is finite; only a frame past
//! it (values near `f32::MAX`) or with a NaN is checked vertex by vertex, after the caller
//! redoes the product by column.

use std::collections::BTreeMap;

use multiversion::multiversion;
use xface_plugin_api::Vec3;

/// Rows per block: eight `f32` lanes, one AVX register per component.
pub(super) const LANES: usize = 8;

type Lanes = [f32; LANES];

/// Each block's sums, as the kernel leaves them for the scatter into the positions; kept in
/// the pose so that no frame allocates.
#[derive(Clone, Debug, Default)]
pub(super) struct BlockSums(Vec<[Lanes; 3]>);

/// The linear regions' weights by block of rows (module docs).
#[derive(Clone, Debug, Default)]
pub(super) struct FusedProduct {
    /// The face vertices the product writes, ordered by the groups that touch them
    /// ([`by_groups`]); block `b` holds `rows[LANES·b ..]`, at most `LANES` of them.
    rows: Vec<u32>,
    /// End of each block's pairs in `pair_groups` / `pair_weights` (start: the previous
    /// block's end).
    pair_ends: Vec<u32>,
    pair_groups: Vec<u32>,
    pair_weights: Vec<Lanes>,
    /// Each block's rest positions, x, y and z lanes.
    rest: Vec<[Lanes; 3]>,
    /// The blocks each group touches:
    /// `group_blocks[group_block_ends[g - 1]..group_block_ends[g]]`.
    group_block_ends: Vec<u32>,
    group_blocks: Vec<u32>,
    /// Group displacements (largest component) up to which every row stays finite.
    finite_limit: f32,
}

impl FusedProduct {
    /// Lays out weight columns (for each group, its `(face vertex, weight)` entries) over the
    /// rows they touch.
    pub(super) fn new(columns: &[&[(u32, f32)]], rows: &[u32], rest: &[Vec3]) -> FusedProduct {
        let rows = &by_groups(columns, rows);
        let slot_of: BTreeMap<u32, usize> = rows.iter().enumerate().map(|(i, &r)| (r, i)).collect();
        let mut pairs: BTreeMap<(usize, u32), Lanes> = BTreeMap::new();
        for (g, column) in columns.iter().enumerate() {
            for &(row, weight) in column.iter() {
                let slot = slot_of[&row];
                let lanes = pairs
                    .entry((slot / LANES, g as u32))
                    .or_insert([0.0; LANES]);
                lanes[slot % LANES] += weight;
            }
        }
        let block_count = rows.len().div_ceil(LANES);
        let mut product = FusedProduct {
            rows: rows.to_vec(),
            ..FusedProduct::default()
        };
        let mut blocks_of_group: Vec<Vec<u32>> = vec![Vec::new(); columns.len()];
        pairs
            .keys()
            .for_each(|&(b, g)| blocks_of_group[g as usize].push(b as u32));
        for blocks in blocks_of_group {
            product.group_blocks.extend(blocks);
            product
                .group_block_ends
                .push(product.group_blocks.len() as u32);
        }
        let mut row_weight_sums = vec![0.0f64; rows.len()];
        let mut pairs = pairs.into_iter().peekable();
        for b in 0..block_count {
            while let Some(((_, g), weights)) = pairs.next_if(|((block, _), _)| *block == b) {
                for (lane, w) in weights.iter().enumerate() {
                    if let Some(sum) = row_weight_sums.get_mut(b * LANES + lane) {
                        *sum += f64::from(w.abs());
                    }
                }
                product.pair_groups.push(g);
                product.pair_weights.push(weights);
            }
            let block_rows = &rows[b * LANES..rows.len().min((b + 1) * LANES)];
            product.pair_ends.push(product.pair_groups.len() as u32);
            let mut lanes = [[0.0; LANES]; 3];
            for (lane, &row) in block_rows.iter().enumerate() {
                (0..3).for_each(|k| lanes[k][lane] = rest[row as usize][k]);
            }
            product.rest.push(lanes);
        }
        let largest_rest = rows
            .iter()
            .flat_map(|&r| rest[r as usize])
            .fold(0.0f32, |m, c| m.max(c.abs()));
        let largest_sum = row_weight_sums.iter().fold(0.0f64, |m, &s| m.max(s));
        // Half of f32's range minus the rest, over the weights' largest row sum: the sum in
        // f32 (a few rounding steps of 2⁻²⁴ each) stays far inside the range.
        let headroom = f64::from(f32::MAX) * 0.5 - f64::from(largest_rest);
        product.finite_limit = if largest_sum > 0.0 {
            (headroom / largest_sum).min(f64::from(f32::MAX)) as f32
        } else {
            f32::MAX
        };
        product
    }

    /// The face vertices the product writes, in block order.
    pub(super) fn rows(&self) -> &[u32] {
        &self.rows
    }

    /// Number of blocks.
    pub(super) fn block_count(&self) -> usize {
        self.pair_ends.len()
    }

    /// The rows of block `b`.
    pub(super) fn block_rows(&self, b: usize) -> &[u32] {
        &self.rows[b * LANES..self.rows.len().min((b + 1) * LANES)]
    }

    /// Bytes the product reads per frame: weights, group indices, rest lanes, block ends and
    /// rows (the sums it writes and reads back, and the positions, come on top).
    pub(super) fn bytes_per_frame(&self) -> usize {
        self.pair_weights.len() * std::mem::size_of::<Lanes>()
            + self.pair_groups.len() * 4
            + self.rest.len() * std::mem::size_of::<[Lanes; 3]>()
            + self.pair_ends.len() * 4
            + self.rows.len() * 4
    }

    /// Number of (block, group) pairs: `LANES` weights each.
    pub(super) fn pair_count(&self) -> usize {
        self.pair_groups.len()
    }

    /// Writes `rest + Σ weight · displacement` into every row of `positions`, from each
    /// group's displacement; sets `changed[b]` for each block one of whose groups has `moved`
    /// (its displacement differs from the frame before). Returns whether every row is
    /// certainly finite (else the caller checks them).
    pub(super) fn apply(
        &self,
        displacements: &[Vec3],
        moved: &[bool],
        sums: &mut BlockSums,
        positions: &mut [Vec3],
        changed: &mut [bool],
    ) -> bool {
        // `<` is false for a NaN, so a NaN displacement counts as past the limit.
        let within = displacements
            .iter()
            .flatten()
            .all(|d| d.abs() < self.finite_limit);
        let mut start = 0;
        for (&end, &moved) in self.group_block_ends.iter().zip(moved) {
            if moved {
                for &b in &self.group_blocks[start..end as usize] {
                    changed[b as usize] = true;
                }
            }
            start = end as usize;
        }
        let sums = &mut sums.0;
        sums.resize(self.rest.len(), [[0.0; LANES]; 3]);
        block_sums(
            &self.rest,
            &self.pair_ends,
            &self.pair_groups,
            &self.pair_weights,
            displacements,
            sums,
        );
        // Outside the kernel: there, taking the lanes apart makes the compiler keep its sums in
        // scalars (four times the instructions).
        for (rows, [x, y, z]) in self.rows.chunks(LANES).zip(sums.iter()) {
            for (((&row, &x), &y), &z) in rows.iter().zip(x).zip(y).zip(z) {
                positions[row as usize] = [x, y, z];
            }
        }
        within
    }
}

/// The rows ordered by the groups that touch them (then by vertex), so that the rows of a
/// block share their groups and its lanes are full: rows in vertex order put a zone's edge
/// and its neighbour's in one block, each group with a few lanes of weights.
fn by_groups(columns: &[&[(u32, f32)]], rows: &[u32]) -> Vec<u32> {
    let mut groups_of: BTreeMap<u32, Vec<u32>> = rows.iter().map(|&r| (r, Vec::new())).collect();
    for (g, column) in columns.iter().enumerate() {
        for &(row, _) in column.iter() {
            if let Some(groups) = groups_of.get_mut(&row) {
                groups.push(g as u32);
            }
        }
    }
    let mut ordered: Vec<(Vec<u32>, u32)> = groups_of.into_iter().map(|(r, g)| (g, r)).collect();
    ordered.sort_unstable();
    ordered.into_iter().map(|(_, r)| r).collect()
}

/// Every block's positions into `sums`: its rest lanes plus each of its pairs' weights times
/// the pair's group displacement. One call for all blocks, so that the SIMD version's
/// dispatch and the sums' trip through memory are paid once a frame, not once a block.
#[multiversion(targets("x86_64+avx2+fma", "x86_64+sse4.1", "aarch64+neon"))]
fn block_sums(
    rest: &[[Lanes; 3]],
    pair_ends: &[u32],
    groups: &[u32],
    weights: &[Lanes],
    displacements: &[Vec3],
    sums: &mut [[Lanes; 3]],
) {
    let mut start = 0;
    for ((rest, &end), sum) in rest.iter().zip(pair_ends).zip(sums) {
        let end = end as usize;
        let [mut x, mut y, mut z] = *rest;
        for (&g, w) in groups[start..end].iter().zip(&weights[start..end]) {
            let d = displacements[g as usize];
            for lane in 0..LANES {
                x[lane] += w[lane] * d[0];
                y[lane] += w[lane] * d[1];
                z[lane] += w[lane] * d[2];
            }
        }
        *sum = [x, y, z];
        start = end;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two groups over eleven rows, one of them untouched: ordered by group, two blocks, the
    /// second partial.
    fn product() -> (FusedProduct, Vec<Vec3>) {
        let rest: Vec<Vec3> = (0..12).map(|v| [v as f32, 1.0, -2.0]).collect();
        let first: Vec<(u32, f32)> = (0..8).map(|v| (v, 0.5)).collect();
        let second = vec![(3, 1.0), (9, 0.25), (11, -1.0)];
        let rows: Vec<u32> = (0..9).chain([9, 11]).collect();
        (FusedProduct::new(&[&first, &second], &rows, &rest), rest)
    }

    #[test]
    fn rows_get_rest_plus_weighted_displacements() {
        let (product, rest) = product();
        assert_eq!(product.block_count(), 2);
        assert_eq!(product.block_rows(0), &[8, 0, 1, 2, 4, 5, 6, 7]);
        assert_eq!(product.block_rows(1), &[3, 9, 11]);
        let mut positions = rest.clone();
        let mut changed = vec![false; 2];
        let d = [[2.0, 0.0, 0.0], [0.0, 4.0, 0.0]];
        let mut sums = BlockSums::default();
        assert!(product.apply(&d, &[true, true], &mut sums, &mut positions, &mut changed));
        assert_eq!(positions[0], [1.0, 1.0, -2.0]);
        assert_eq!(positions[3], [4.0, 5.0, -2.0]);
        assert_eq!(positions[8], rest[8]);
        assert_eq!(positions[9], [9.0, 2.0, -2.0]);
        assert_eq!(positions[10], rest[10]);
        assert_eq!(positions[11], [11.0, -3.0, -2.0]);
        assert_eq!(changed, [true, true]);
        changed.fill(false);
        assert!(product.apply(&d, &[false, false], &mut sums, &mut positions, &mut changed));
        assert_eq!(changed, [false, false], "no group moved");
        assert!(product.apply(&d, &[false, true], &mut sums, &mut positions, &mut changed));
        assert_eq!(
            changed,
            [false, true],
            "the second group misses the first block"
        );
        changed.fill(false);
        assert!(product.apply(&d, &[true, false], &mut sums, &mut positions, &mut changed));
        assert_eq!(changed, [true, true], "the first group touches both blocks");
    }

    #[test]
    fn displacements_past_the_finite_limit_ask_for_a_check() {
        let (product, rest) = product();
        let mut positions = rest;
        let mut changed = vec![false; 2];
        let zero = [true; 2];
        let mut sums = BlockSums::default();
        let huge = [[f32::MAX, 0.0, 0.0], [0.0, 0.0, 0.0]];
        assert!(!product.apply(&huge, &zero, &mut sums, &mut positions, &mut changed));
        let nan = [[f32::NAN, 0.0, 0.0], [0.0, 0.0, 0.0]];
        assert!(!product.apply(&nan, &zero, &mut sums, &mut positions, &mut changed));
        let limit = [[product.finite_limit * 0.99, 0.0, 0.0], [0.0; 3]];
        assert!(product.apply(&limit, &zero, &mut sums, &mut positions, &mut changed));
        assert!(positions.iter().flatten().all(|c| c.is_finite()));
    }
}
