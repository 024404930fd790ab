//! Broad phase: a hashed uniform grid built by counting sort, O(N). Each body is binned by its
//! centroid in cells of edge ≥ twice the largest bounding radius, so candidates lie in the 27
//! surrounding cells. Output pairs (i < j) come sorted, whatever the thread count. The engine's
//! candidate pairs come from a Verlet list over it (`Engine::candidate_pairs`).

use super::contact::keys::pair_key;
use super::engine::Engine;
use super::state::Motion;
use crate::geom::V3;
use rayon::prelude::*;

fn hash(c: [i64; 3], mask: usize) -> usize {
    let h = (c[0].wrapping_mul(73_856_093))
        ^ (c[1].wrapping_mul(19_349_663))
        ^ (c[2].wrapping_mul(83_492_791));
    (h as u64 as usize) & mask
}

/// Pairs (i, j), i < j, whose bounding spheres overlap, sorted by (i, j).
pub fn sphere_pairs(pos: &[V3], radius: &[f64]) -> Vec<(u32, u32)> {
    let n = pos.len();
    if n < 2 {
        return Vec::new();
    }
    let rmax = radius.iter().cloned().fold(0.0, f64::max);
    let h = (2.0 * rmax).max(f64::MIN_POSITIVE);
    let cell: Vec<[i64; 3]> = pos
        .iter()
        .map(|p| {
            [
                (p.x / h).floor() as i64,
                (p.y / h).floor() as i64,
                (p.z / h).floor() as i64,
            ]
        })
        .collect();
    let size = (2 * n).next_power_of_two();
    let mask = size - 1;
    let mut start = vec![0u32; size + 1];
    for c in &cell {
        start[hash(*c, mask) + 1] += 1;
    }
    for k in 0..size {
        start[k + 1] += start[k];
    }
    let mut fill = start.clone();
    let mut sorted = vec![0u32; n];
    for (i, c) in cell.iter().enumerate() {
        let b = hash(*c, mask);
        sorted[fill[b] as usize] = i as u32;
        fill[b] += 1;
    }
    let per_body: Vec<Vec<(u32, u32)>> = (0..n)
        .into_par_iter()
        .map(|i| {
            let mut out = Vec::new();
            let c = cell[i];
            for dx in -1..=1 {
                for dy in -1..=1 {
                    for dz in -1..=1 {
                        let nc = [c[0] + dx, c[1] + dy, c[2] + dz];
                        let b = hash(nc, mask);
                        for &j in &sorted[start[b] as usize..start[b + 1] as usize] {
                            let ju = j as usize;
                            if ju <= i || cell[ju] != nc {
                                continue;
                            }
                            let r = radius[i] + radius[ju];
                            if (pos[i] - pos[ju]).norm_squared() <= r * r {
                                out.push((i as u32, j));
                            }
                        }
                    }
                }
            }
            out.sort_unstable();
            out
        })
        .collect();
    per_body.into_iter().flatten().collect()
}

/// A Verlet list: sphere pairs found with every radius grown by half a skin, reused until some
/// body has moved more than half the skin since the list was built. Any pair that can touch
/// before then is already in the list.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct VerletList {
    pairs: Vec<(u32, u32)>,
    reference: Vec<V3>,
    skin: f64,
    valid: bool,
    /// Times the list was rebuilt.
    pub rebuilds: u64,
}

impl VerletList {
    /// Forget the list (bodies were added or removed).
    pub fn invalidate(&mut self) {
        self.valid = false;
    }

    /// Bring the list up to date for these positions (m), bounding radii (m) and skin (m);
    /// returns true when it was rebuilt.
    pub fn update(&mut self, pos: &[V3], radius: &[f64], skin: f64) -> bool {
        let moved = self.valid
            && self.reference.len() == pos.len()
            && self.skin == skin
            && pos
                .iter()
                .zip(&self.reference)
                .all(|(p, r)| (p - r).norm_squared() <= 0.25 * skin * skin);
        if moved {
            return false;
        }
        let grown: Vec<f64> = radius.iter().map(|r| r + 0.5 * skin).collect();
        self.pairs = sphere_pairs(pos, &grown);
        self.reference = pos.to_vec();
        self.skin = skin;
        self.valid = true;
        self.rebuilds += 1;
        true
    }

    /// The candidate pairs (i < j, sorted).
    pub fn pairs(&self) -> &[(u32, u32)] {
        &self.pairs
    }
}

impl Engine {
    /// Broad phase: pairs whose bounding spheres overlap and that may touch (not both
    /// non-dynamic, not joined by a face that still acts as a bond or a closed crack). A
    /// Verlet list with a skin of a tenth of the largest radius is rebuilt only when some body
    /// has moved half the skin.
    pub(in crate::dem) fn candidate_pairs(&mut self) -> Vec<(u32, u32)> {
        let b = &self.bodies;
        let radius: Vec<f64> = (0..b.len())
            .map(|i| self.shapes.shapes[b.shape[i] as usize].radius * b.scale[i])
            .collect();
        let skin = 0.1 * radius.iter().cloned().fold(0.0, f64::max);
        if self.pair_list.update(&b.pos, &radius, skin) {
            self.free_pairs.clear();
            self.bonded_pairs.clear();
            for &(i, j) in self.pair_list.pairs() {
                match self.bonded.get(&pair_key(i, j)) {
                    Some(&f) => self.bonded_pairs.push((i, j, f)),
                    None => self.free_pairs.push((i, j)),
                }
            }
        }
        let may_touch = |i: u32, j: u32| {
            let (iu, ju) = (i as usize, j as usize);
            if b.motion[iu] != Motion::Dynamic && b.motion[ju] != Motion::Dynamic {
                return false;
            }
            let r = radius[iu] + radius[ju];
            (b.pos[iu] - b.pos[ju]).norm_squared() <= r * r
        };
        let free = self
            .free_pairs
            .iter()
            .copied()
            .filter(|&(i, j)| may_touch(i, j));
        // A face that still acts as a bond or a closed crack keeps its pair out of contact.
        let open: Vec<(u32, u32)> = self
            .bonded_pairs
            .iter()
            .filter(|&&(i, j, f)| self.bonds.face_contact[f as usize] && may_touch(i, j))
            .map(|&(i, j, _)| (i, j))
            .collect();
        if open.is_empty() {
            return free.collect();
        }
        // Both lists are in the Verlet list's (sorted) order: merge them.
        let mut out: Vec<(u32, u32)> = free.chain(open).collect();
        out.sort_unstable();
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    #[test]
    fn grid_finds_exactly_the_brute_force_pairs() {
        let mut rng = Rng::new(11);
        let n = 500;
        let pos: Vec<V3> = (0..n)
            .map(|_| V3::new(rng.uniform(), rng.uniform(), rng.uniform()))
            .collect();
        let rad: Vec<f64> = (0..n).map(|_| rng.range(0.01, 0.05)).collect();
        let got = sphere_pairs(&pos, &rad);
        let mut want = Vec::new();
        for i in 0..n {
            for j in i + 1..n {
                if (pos[i] - pos[j]).norm() <= rad[i] + rad[j] {
                    want.push((i as u32, j as u32));
                }
            }
        }
        assert_eq!(got, want);
    }

    #[test]
    fn verlet_list_keeps_every_pair_that_can_touch_until_rebuilt() {
        let mut rng = Rng::new(12);
        let n = 300;
        let mut pos: Vec<V3> = (0..n)
            .map(|_| V3::new(rng.uniform(), rng.uniform(), rng.uniform()))
            .collect();
        let rad = vec![0.03; n];
        let mut list = VerletList::default();
        let skin = 0.02;
        for _ in 0..50 {
            list.update(&pos, &rad, skin);
            for (i, j) in sphere_pairs(&pos, &rad) {
                assert!(list.pairs().binary_search(&(i, j)).is_ok());
            }
            for p in pos.iter_mut() {
                *p += rng.unit_vector() * 0.003;
            }
        }
        assert!(list.rebuilds > 1 && list.rebuilds < 50);
    }
}
