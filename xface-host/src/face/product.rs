//! The fused product of the linear regions, laid out to stream.
//!
//! The vertices the product moves are covered by blocks of [`LANES`] consecutive face
//! vertices. Each block stores, for every weight group that touches one of its vertices, the
//! group and its [`LANES`] weights (zero where the group misses a vertex), and its vertices'
//! rest positions by component. A frame sums `weight · displacement` over a block's groups in
//! registers, one lane per vertex, interleaves the sums into `x y z` and stores them as one
//! run of the positions: no reset pass, no scattered writes. On AVX2 the kernel is written with
//! its intrinsics (the interleave is three permutes and six blends a block); elsewhere the
//! compiler vectorises the sums for the CPU at hand. Both multiply, then add, in the same
//! order, so every CPU gives the same bits.
//!
//! Blocks of consecutive vertices fill fewer lanes than blocks of rows ordered by their
//! groups (55 against 83 % on the default face, 28 against 57 % on MediaPipe's), but a block
//! of scattered rows costs twelve instructions a row to write back: the default face's
//! deformation took 95.9k instructions a frame that way, 67.0k this way (callgrind).
//!
//! For the normals, the rows are cut into *sets* by the groups that touch them: a set has
//! changed when one of its groups moved, so the normals redo only what the frame moved.
//!
//! Finite output is guaranteed without looking at every vertex: a row moves at most
//! `max |displacement| · Σ|weight|` from a finite rest, so when the frame's largest group
//! displacement is under [`FusedProduct::finite_limit`] every row is finite; only a frame past
//! it (values near `f32::MAX`) or with a NaN is checked vertex by vertex, after the caller
//! redoes the product by column.

use std::collections::BTreeMap;

use fixedbitset::{Block, FixedBitSet};
use multiversion::multiversion;
use xface_plugin_api::Vec3;

/// Rows per block: eight `f32` lanes, one AVX register per component.
pub(super) const LANES: usize = 8;

type Lanes = [f32; LANES];

/// Each weight group's displacement, every component repeated over the lanes, as the kernel
/// reads it; kept in the pose so that no frame allocates.
#[derive(Clone, Debug, Default)]
pub(super) struct GroupLanes(Vec<[Lanes; 3]>);

/// The linear regions' weights by block of consecutive vertices (module docs).
#[derive(Clone, Debug, Default)]
pub(super) struct FusedProduct {
    /// Each block's first face vertex: block `b` covers the [`LANES`] vertices from
    /// `starts[b]`, and writes them all (those no group touches at rest).
    starts: Vec<u32>,
    /// The face vertices the product moves, ascending.
    rows: Vec<u32>,
    /// Each row's set: rows touched by the same weight groups share one, and a set changes
    /// when one of its groups moved (what the normals ask).
    row_sets: Vec<u32>,
    set_count: usize,
    /// End of each block's pairs in `pair_groups` / `pair_weights` (start: the previous
    /// block's end).
    pair_ends: Vec<u32>,
    pair_groups: Vec<u32>,
    pair_weights: Vec<Lanes>,
    /// Each block's rest positions, x, y and z lanes.
    rest: Vec<[Lanes; 3]>,
    /// The sets each group touches, as words of a bit set over the sets (index, bits):
    /// `group_words[group_word_ends[g - 1]..group_word_ends[g]]`. A group's sets are few
    /// words apart, so marking them is a handful of ORs (the makehuman-17k face: 35 groups,
    /// 2,515 sets marked one by one, 145 words).
    group_word_ends: Vec<u32>,
    group_words: Vec<(u32, Block)>,
    /// Group displacements (largest component) up to which every row stays finite.
    finite_limit: f32,
}

impl FusedProduct {
    /// Lays out weight columns (for each group, its `(face vertex, weight)` entries) over the
    /// rows they touch (ascending), on a face of `rest.len()` vertices.
    pub(super) fn new(columns: &[&[(u32, f32)]], rows: &[u32], rest: &[Vec3]) -> FusedProduct {
        let mut product = FusedProduct {
            rows: rows.to_vec(),
            ..FusedProduct::default()
        };
        product.cover(rows, rest.len());
        // Every block's weights of each group over the vertices it covers, so that a row
        // covered by two blocks (the last one is moved back to fit in the face) gets the
        // same sum from both.
        let mut blocks_at: BTreeMap<u32, Vec<usize>> = BTreeMap::new();
        for (b, &start) in product.starts.iter().enumerate() {
            (start..start + LANES as u32).for_each(|v| blocks_at.entry(v).or_default().push(b));
        }
        let mut pairs: BTreeMap<(usize, u32), Lanes> = BTreeMap::new();
        for (g, column) in columns.iter().enumerate() {
            for &(row, weight) in column.iter() {
                for &b in blocks_at.get(&row).map_or(&[][..], Vec::as_slice) {
                    let lane = (row - product.starts[b]) as usize;
                    pairs.entry((b, g as u32)).or_insert([0.0; LANES])[lane] += weight;
                }
            }
        }
        product.sets(columns);
        let mut largest_sum = 0.0f64;
        let mut pairs = pairs.into_iter().peekable();
        for b in 0..product.starts.len() {
            let mut weight_sums = [0.0f64; LANES];
            while let Some(((_, g), weights)) = pairs.next_if(|((block, _), _)| *block == b) {
                for (sum, w) in weight_sums.iter_mut().zip(weights) {
                    *sum += f64::from(w.abs());
                }
                product.pair_groups.push(g);
                product.pair_weights.push(weights);
            }
            largest_sum = weight_sums.iter().fold(largest_sum, |m, &s| m.max(s));
            product.pair_ends.push(product.pair_groups.len() as u32);
            let mut lanes = [[0.0; LANES]; 3];
            for (lane, v) in (product.starts[b] as usize..).take(LANES).enumerate() {
                (0..3).for_each(|k| lanes[k][lane] = rest.get(v).map_or(0.0, |p| p[k]));
            }
            product.rest.push(lanes);
        }
        let largest_rest = rest.iter().flatten().fold(0.0f32, |m, c| m.max(c.abs()));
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

    /// Blocks of [`LANES`] consecutive vertices over the rows: each starts at the first row
    /// the ones before miss, moved back to end inside a face of `vertices` (when it has that
    /// many).
    fn cover(&mut self, rows: &[u32], vertices: usize) {
        let last_start = vertices.saturating_sub(LANES) as u32;
        let mut next = 0;
        while let Some(&first) = rows.get(next) {
            let start = first.min(last_start);
            next += rows[next..].partition_point(|&r| r < start + LANES as u32);
            self.starts.push(start);
        }
    }

    /// Each row's set of groups, numbered, and each group's sets.
    fn sets(&mut self, columns: &[&[(u32, f32)]]) {
        let mut groups_of: BTreeMap<u32, Vec<u32>> = BTreeMap::new();
        for (g, column) in columns.iter().enumerate() {
            for &(row, _) in column.iter() {
                groups_of.entry(row).or_default().push(g as u32);
            }
        }
        let mut numbers: BTreeMap<&[u32], u32> = BTreeMap::new();
        let mut sets_of_group: Vec<Vec<u32>> = vec![Vec::new(); columns.len()];
        for &row in &self.rows {
            let groups = groups_of.get(&row).map_or(&[][..], Vec::as_slice);
            let next = numbers.len() as u32;
            let set = *numbers.entry(groups).or_insert_with(|| {
                groups
                    .iter()
                    .for_each(|&g| sets_of_group[g as usize].push(next));
                next
            });
            self.row_sets.push(set);
        }
        self.set_count = numbers.len();
        for sets in sets_of_group {
            let mut words: BTreeMap<u32, Block> = BTreeMap::new();
            for set in sets {
                *words.entry(set / Block::BITS).or_default() |= 1 << (set % Block::BITS);
            }
            self.group_words.extend(words);
            self.group_word_ends.push(self.group_words.len() as u32);
        }
    }

    /// The face vertices the product moves, ascending.
    pub(super) fn rows(&self) -> &[u32] {
        &self.rows
    }

    /// Each row's set (aligned with [`FusedProduct::rows`]).
    pub(super) fn row_sets(&self) -> &[u32] {
        &self.row_sets
    }

    /// Number of sets.
    pub(super) fn set_count(&self) -> usize {
        self.set_count
    }

    /// Bytes the product reads per frame: weights, group indices, rest lanes and block
    /// starts and ends (the positions it writes come on top).
    pub(super) fn bytes_per_frame(&self) -> usize {
        self.pair_weights.len() * std::mem::size_of::<Lanes>()
            + self.pair_groups.len() * 4
            + self.rest.len() * std::mem::size_of::<[Lanes; 3]>()
            + self.starts.len() * 8
    }

    /// Puts every vertex the blocks write back at rest.
    pub(super) fn reset(&self, rest: &[Vec3], positions: &mut [Vec3]) {
        for &start in &self.starts {
            let run = start as usize..(start as usize + LANES).min(rest.len());
            positions[run.clone()].copy_from_slice(&rest[run]);
        }
    }

    /// Number of (block, group) pairs: `LANES` weights each.
    pub(super) fn pair_count(&self) -> usize {
        self.pair_groups.len()
    }

    /// Writes `rest + Σ weight · displacement` into every vertex of every block in
    /// `positions`, from each group's displacement; inserts in `changed` each set one of
    /// whose groups has `moved` (its displacement differs from the frame before). Returns
    /// whether every row is certainly finite (else the caller checks them).
    pub(super) fn apply(
        &self,
        displacements: &[Vec3],
        moved: &[bool],
        lanes: &mut GroupLanes,
        positions: &mut [Vec3],
        changed: &mut FixedBitSet,
    ) -> bool {
        // `<` is false for a NaN, so a NaN displacement counts as past the limit.
        let within = displacements
            .iter()
            .flatten()
            .all(|d| d.abs() < self.finite_limit);
        let words = changed.as_mut_slice();
        let mut start = 0;
        for (&end, &moved) in self.group_word_ends.iter().zip(moved) {
            if moved {
                for &(word, bits) in &self.group_words[start..end as usize] {
                    words[word as usize] |= bits;
                }
            }
            start = end as usize;
        }
        let lanes = &mut lanes.0;
        lanes.resize(displacements.len(), [[0.0; LANES]; 3]);
        for (lanes, d) in lanes.iter_mut().zip(displacements) {
            *lanes = [[d[0]; LANES], [d[1]; LANES], [d[2]; LANES]];
        }
        let blocks = Blocks {
            starts: &self.starts,
            rest: &self.rest,
            pair_ends: &self.pair_ends,
            groups: &self.pair_groups,
            weights: &self.pair_weights,
        };
        blocks.write(lanes, positions.as_flattened_mut());
        within
    }
}

/// The blocks as the kernel reads them.
struct Blocks<'a> {
    starts: &'a [u32],
    rest: &'a [[Lanes; 3]],
    pair_ends: &'a [u32],
    groups: &'a [u32],
    weights: &'a [Lanes],
}

impl Blocks<'_> {
    /// Every block's positions: its rest lanes plus each of its pairs' weights times the
    /// pair's group displacement (`lanes`, by group), summed one lane per vertex in pair
    /// order (a multiply, then an add: the same sums on every CPU), interleaved into `x y z`
    /// and stored as one run of `positions`.
    // The one call of a function built for AVX2, after checking that the CPU has it.
    #[allow(unsafe_code)]
    fn write(&self, lanes: &[[Lanes; 3]], positions: &mut [f32]) {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2, checked just above: all that `write_avx2` needs.
            return unsafe { self.write_avx2(lanes, positions) };
        }
        self.write_portable(lanes, positions);
    }

    /// [`Blocks::write`] on AVX2: a block's sums stay in three registers, and are interleaved
    /// there by permutes and blends, so a block is three stores.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn write_avx2(&self, lanes: &[[Lanes; 3]], positions: &mut [f32]) {
        use std::arch::x86_64::{
            __m256, __m256i, _mm256_add_ps, _mm256_blend_ps, _mm256_mul_ps,
            _mm256_permutevar8x32_ps,
        };
        let load = |a: &Lanes| -> __m256 { bytemuck::cast(*a) };
        let index = |i: [i32; LANES]| -> __m256i { bytemuck::cast(i) };
        // Lane j of output register k is vertex (8k + j) / 3's component (8k + j) % 3. Each
        // component's lanes are permuted so that every register takes them at the same lanes
        // of the three, then blended: register 0 takes x at lanes 0, 3, 6, y at 1, 4, 7 and z
        // at 2, 5; register 1 z, x, y there; register 2 y, z, x.
        let [gx, gy, gz] = [
            [0, 3, 6, 1, 4, 7, 2, 5],
            [5, 0, 3, 6, 1, 4, 7, 2],
            [2, 5, 0, 3, 6, 1, 4, 7],
        ]
        .map(index);
        let interleave =
            |a, b, c| _mm256_blend_ps::<0b0010_0100>(_mm256_blend_ps::<0b1001_0010>(a, b), c);
        let mut first = 0;
        let blocks = self.starts.iter().zip(self.rest).zip(self.pair_ends);
        for ((&start, rest), &end) in blocks {
            let [mut x, mut y, mut z] = rest.map(|r| load(&r));
            let mut add = |g: u32, w: &Lanes| {
                let w = load(w);
                let d = &lanes[g as usize];
                x = _mm256_add_ps(x, _mm256_mul_ps(w, load(&d[0])));
                y = _mm256_add_ps(y, _mm256_mul_ps(w, load(&d[1])));
                z = _mm256_add_ps(z, _mm256_mul_ps(w, load(&d[2])));
            };
            // Two pairs a turn (still one chain of sums in pair order): a loop of one pair a
            // turn ran at up to half speed on Zen 5 when its last bytes fell in the next 64-byte
            // line, which the linker's placement decides.
            let (groups, weights) = (
                &self.groups[first..end as usize],
                &self.weights[first..end as usize],
            );
            let (group_twos, weight_twos) = (groups.chunks_exact(2), weights.chunks_exact(2));
            let odd = group_twos.remainder().iter().zip(weight_twos.remainder());
            for (g, w) in group_twos.zip(weight_twos) {
                add(g[0], &w[0]);
                add(g[1], &w[1]);
            }
            for (&g, w) in odd {
                add(g, w);
            }
            first = end as usize;
            let (x, y, z) = (
                _mm256_permutevar8x32_ps(x, gx),
                _mm256_permutevar8x32_ps(y, gy),
                _mm256_permutevar8x32_ps(z, gz),
            );
            let interleaved: [Lanes; 3] = [
                interleave(x, y, z),
                interleave(z, x, y),
                interleave(y, z, x),
            ]
            .map(bytemuck::cast);
            let at = 3 * start as usize;
            match positions.get_mut(at..at + 3 * LANES) {
                Some(run) => {
                    for (run, lanes) in run.chunks_exact_mut(LANES).zip(&interleaved) {
                        run.copy_from_slice(lanes);
                    }
                }
                None => store(positions, start, &bytemuck::cast(interleaved)),
            }
        }
    }

    /// [`Blocks::write`] without AVX2: the same sums, lane by lane.
    fn write_portable(&self, lanes: &[[Lanes; 3]], positions: &mut [f32]) {
        let mut first = 0;
        let blocks = self.starts.iter().zip(self.rest).zip(self.pair_ends);
        for ((&start, rest), &end) in blocks {
            let end = end as usize;
            let sums = block_sum(
                rest,
                &self.groups[first..end],
                &self.weights[first..end],
                lanes,
            );
            first = end;
            let mut out = [0.0; 3 * LANES];
            for (lane, vertex) in out.chunks_exact_mut(3).enumerate() {
                vertex.copy_from_slice(&[sums[0][lane], sums[1][lane], sums[2][lane]]);
            }
            store(positions, start, &out);
        }
    }
}

/// A block's sums, vectorised by the compiler for the CPU at hand.
#[multiversion(targets("x86_64+sse4.1", "aarch64+neon"))]
fn block_sum(
    rest: &[Lanes; 3],
    groups: &[u32],
    weights: &[Lanes],
    lanes: &[[Lanes; 3]],
) -> [Lanes; 3] {
    let [mut x, mut y, mut z] = *rest;
    for (&g, w) in groups.iter().zip(weights) {
        let d = &lanes[g as usize];
        for lane in 0..LANES {
            x[lane] += w[lane] * d[0][lane];
            y[lane] += w[lane] * d[1][lane];
            z[lane] += w[lane] * d[2][lane];
        }
    }
    [x, y, z]
}

/// A block's interleaved positions into the run of vertices from `start` (as many as the face
/// has, for a face smaller than a block).
#[inline]
fn store(positions: &mut [f32], start: u32, out: &[f32; 3 * LANES]) {
    let at = 3 * start as usize;
    match positions.get_mut(at..at + 3 * LANES) {
        Some(run) => run.copy_from_slice(out),
        None => {
            let len = positions.len().saturating_sub(at);
            positions[at.min(at + len)..].copy_from_slice(&out[..len]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two groups over eleven rows of a twelve-vertex face: blocks from vertex 0 and (moved
    /// back to fit) from vertex 4, overlapping on 4–7.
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
        assert_eq!(product.starts, [0, 4]);
        // Sets in row order: {first}, {first, second} (row 3), {} (row 8), {second}.
        assert_eq!(product.row_sets(), &[0, 0, 0, 1, 0, 0, 0, 0, 2, 3, 3]);
        let mut positions = rest.clone();
        let mut changed = FixedBitSet::with_capacity(product.set_count());
        let d = [[2.0, 0.0, 0.0], [0.0, 4.0, 0.0]];
        let mut lanes = GroupLanes::default();
        assert!(product.apply(&d, &[true, true], &mut lanes, &mut positions, &mut changed));
        assert_eq!(positions[0], [1.0, 1.0, -2.0]);
        assert_eq!(positions[3], [4.0, 5.0, -2.0]);
        assert_eq!(
            positions[4],
            [5.0, 1.0, -2.0],
            "written by both blocks, alike"
        );
        assert_eq!(positions[8], rest[8]);
        assert_eq!(positions[9], [9.0, 2.0, -2.0]);
        assert_eq!(positions[10], rest[10], "no group touches it: at rest");
        assert_eq!(positions[11], [11.0, -3.0, -2.0]);
        let marked = |changed: &FixedBitSet| changed.ones().collect::<Vec<_>>();
        assert_eq!(marked(&changed), [0, 1, 3]);
        changed.clear();
        assert!(product.apply(
            &d,
            &[false, false],
            &mut lanes,
            &mut positions,
            &mut changed
        ));
        assert!(changed.is_clear(), "no group moved");
        assert!(product.apply(&d, &[false, true], &mut lanes, &mut positions, &mut changed));
        assert_eq!(marked(&changed), [1, 3], "the second group's sets");
    }

    #[test]
    fn every_cpu_path_gives_the_same_bits() {
        let rest: Vec<Vec3> = (0..40)
            .map(|v| [v as f32 * 0.37, (v as f32).sin(), -2.0 + v as f32 / 7.0])
            .collect();
        let columns: Vec<Vec<(u32, f32)>> = (0..5u32)
            .map(|g| {
                (0..40u32)
                    .filter(|v| (v + g) % (g + 2) == 0)
                    .map(|v| (v, 0.1 + (v * 7 + g) as f32 / 97.0))
                    .collect()
            })
            .collect();
        let views: Vec<&[(u32, f32)]> = columns.iter().map(Vec::as_slice).collect();
        let mut rows: Vec<u32> = columns.iter().flatten().map(|&(v, _)| v).collect();
        rows.sort_unstable();
        rows.dedup();
        let product = FusedProduct::new(&views, &rows, &rest);
        let d: Vec<Vec3> = (0..5)
            .map(|g| [g as f32 * 0.3, -1.1, 0.7 / (g as f32 + 1.0)])
            .collect();
        let lanes: Vec<[Lanes; 3]> = d.iter().map(|d| d.map(|c| [c; LANES])).collect();
        let blocks = Blocks {
            starts: &product.starts,
            rest: &product.rest,
            pair_ends: &product.pair_ends,
            groups: &product.pair_groups,
            weights: &product.pair_weights,
        };
        let (mut fastest, mut portable) = (rest.clone(), rest.clone());
        blocks.write(&lanes, fastest.as_flattened_mut());
        blocks.write_portable(&lanes, portable.as_flattened_mut());
        let bits = |p: &[Vec3]| p.iter().flatten().map(|c| c.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&fastest), bits(&portable));
        // And both are the sums by column, in group order.
        let mut by_column = rest.clone();
        for (column, d) in columns.iter().zip(&d) {
            for &(v, w) in column {
                (0..3).for_each(|k| by_column[v as usize][k] += w * d[k]);
            }
        }
        assert_eq!(bits(&fastest), bits(&by_column));
    }

    #[test]
    fn a_face_smaller_than_a_block_is_written_as_far_as_it_goes() {
        let rest: Vec<Vec3> = (0..5).map(|v| [v as f32, 0.0, 0.0]).collect();
        let column = [(1, 1.0), (3, 2.0)];
        let product = FusedProduct::new(&[&column], &[1, 3], &rest);
        let mut positions = rest.clone();
        let mut changed = FixedBitSet::with_capacity(product.set_count());
        let mut lanes = GroupLanes::default();
        assert!(product.apply(
            &[[0.0, 1.0, 0.0]],
            &[true],
            &mut lanes,
            &mut positions,
            &mut changed
        ));
        assert_eq!(
            positions,
            [
                [0.0, 0.0, 0.0],
                [1.0, 1.0, 0.0],
                [2.0, 0.0, 0.0],
                [3.0, 2.0, 0.0],
                [4.0, 0.0, 0.0]
            ]
        );
    }

    #[test]
    fn displacements_past_the_finite_limit_ask_for_a_check() {
        let (product, rest) = product();
        let mut positions = rest;
        let mut changed = FixedBitSet::with_capacity(product.set_count());
        let zero = [true; 2];
        let mut lanes = GroupLanes::default();
        let huge = [[f32::MAX, 0.0, 0.0], [0.0, 0.0, 0.0]];
        assert!(!product.apply(&huge, &zero, &mut lanes, &mut positions, &mut changed));
        let nan = [[f32::NAN, 0.0, 0.0], [0.0, 0.0, 0.0]];
        assert!(!product.apply(&nan, &zero, &mut lanes, &mut positions, &mut changed));
        let limit = [[product.finite_limit * 0.99, 0.0, 0.0], [0.0; 3]];
        assert!(product.apply(&limit, &zero, &mut lanes, &mut positions, &mut changed));
        assert!(positions.iter().flatten().all(|c| c.is_finite()));
    }
}
