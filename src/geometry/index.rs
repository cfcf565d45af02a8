//! A bounding-volume hierarchy over boxes (parry's BVH), for "which of these may lie
//! near" queries: maps with thousands of obstacles answer distance and sight queries
//! from the few nearby, not from all.

use parry2d_f64::bounding_volume::Aabb as ParryAabb;
use parry2d_f64::math::Vector;
use parry2d_f64::partitioning::{Bvh, BvhBuildStrategy};

use super::Aabb;

/// Boxes indexed for overlap queries; box `i` is reported as `i`.
#[derive(Debug, Clone)]
pub struct BoxIndex {
    bvh: Bvh,
}

fn to_parry(b: &Aabb) -> ParryAabb {
    ParryAabb::new(
        Vector::new(b.min[0], b.min[1]),
        Vector::new(b.max[0], b.max[1]),
    )
}

impl BoxIndex {
    /// The index of `boxes`.
    pub fn new(boxes: &[Aabb]) -> Self {
        let leaves: Vec<ParryAabb> = boxes.iter().map(to_parry).collect();
        Self {
            bvh: Bvh::from_leaves(BvhBuildStrategy::Binned, &leaves),
        }
    }

    /// Calls `f` with every box that overlaps `query` (edges touching count), in no
    /// particular order (callers combine the results order-independently), until `f`
    /// returns false.
    pub fn overlapping(&self, query: &Aabb, f: impl FnMut(usize) -> bool) {
        let (lo, hi) = (query.min, query.max);
        self.visit(
            |b| b.min[0] <= hi[0] && b.max[0] >= lo[0] && b.min[1] <= hi[1] && b.max[1] >= lo[1],
            f,
        );
    }

    /// Calls `f` with every box that `test` accepts, descending only into the parts of
    /// the tree whose bounding box `test` accepts (so `test` must accept every box that
    /// contains an accepted one), until `f` returns false.
    pub fn visit(&self, test: impl Fn(&Aabb) -> bool, mut f: impl FnMut(usize) -> bool) {
        let leaves = self.bvh.leaves(|node| {
            let (lo, hi) = (node.mins(), node.maxs());
            test(&Aabb {
                min: [lo.x, lo.y],
                max: [hi.x, hi.y],
            })
        });
        for i in leaves {
            if !f(i as usize) {
                return;
            }
        }
    }
}
