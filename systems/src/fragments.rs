//! Fragments: clusters of particles held together by intact bonds, and which of them have been
//! detached from the rock they started in.

use crate::bonds::Bonds;

/// Cluster label of every particle (labels are 0..count; `block` is the largest cluster).
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Clusters {
    pub label: Vec<u32>,
    /// Particles in each cluster.
    pub sizes: Vec<usize>,
    /// The largest cluster.
    pub block: u32,
}

impl Clusters {
    /// Union–find over the intact bonds.
    pub fn of(particle_count: usize, bonds: &Bonds) -> Self {
        let mut parent: Vec<u32> = (0..particle_count as u32).collect();
        fn root(parent: &mut [u32], mut i: u32) -> u32 {
            while parent[i as usize] != i {
                let up = parent[parent[i as usize] as usize];
                parent[i as usize] = up;
                i = up;
            }
            i
        }
        for b in bonds.list.iter().filter(|b| b.intact) {
            let (ri, rj) = (root(&mut parent, b.i), root(&mut parent, b.j));
            if ri != rj {
                parent[ri.max(rj) as usize] = ri.min(rj);
            }
        }
        let mut label = vec![u32::MAX; particle_count];
        let mut of_root = std::collections::HashMap::new();
        let mut sizes = Vec::new();
        for i in 0..particle_count as u32 {
            let r = root(&mut parent, i);
            let next = of_root.len() as u32;
            let l = *of_root.entry(r).or_insert(next);
            if l as usize == sizes.len() {
                sizes.push(0);
            }
            sizes[l as usize] += 1;
            label[i as usize] = l;
        }
        let block = (0..sizes.len())
            .max_by_key(|&k| (sizes[k], std::cmp::Reverse(k)))
            .unwrap_or(0) as u32;
        Self {
            label,
            sizes,
            block,
        }
    }

    /// Which particles have left the rock they started in: for every cluster of `initial` (the
    /// clusters at the start) with two or more particles, its members that are no longer in the
    /// current cluster holding most of them. Particles that started unbonded are never detached.
    pub fn detached_since(&self, initial: &Clusters) -> Vec<bool> {
        let mut votes = std::collections::HashMap::<(u32, u32), usize>::new();
        for i in 0..self.label.len() {
            *votes.entry((initial.label[i], self.label[i])).or_default() += 1;
        }
        let mut keeper = std::collections::HashMap::<u32, (usize, u32)>::new();
        for (&(start, now), &n) in &votes {
            let best = keeper.entry(start).or_insert((0, u32::MAX));
            if (n, std::cmp::Reverse(now)) > (best.0, std::cmp::Reverse(best.1)) {
                *best = (n, now);
            }
        }
        (0..self.label.len())
            .map(|i| {
                let start = initial.label[i];
                initial.sizes[start as usize] >= 2 && keeper[&start].1 != self.label[i]
            })
            .collect()
    }
}
