//! Streams: many incoherent rays traced with several in flight, so that their cache misses
//! overlap.

use glam::Vec3;

use super::Bvh;
use super::walk::{Walk, with_stacks};

/// Hierarchies larger than this many bytes are traced by interleaving rays (see
/// [`Bvh::intersect_stream`]). Interleaving costs coherent rays their branch prediction, so
/// it pays only once the hierarchy is well beyond the caches (the sizes measured are in
/// `docs/perf.md`).
pub(super) const INTERLEAVE_ABOVE: usize = 8 << 20;

/// Rays in flight at once in [`Bvh::intersect_stream`] and [`Bvh::occluded_stream`].
pub(super) const STREAM: usize = 16;

impl Bvh {
    /// A stream of rays `0..count`: one at a time with `single` when the hierarchy is not
    /// interleaved, else through [`Bvh::interleaved`] with `step`; `done` receives each result
    /// (`miss` for every ray of an empty hierarchy).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub(super) fn stream<R: Copy>(
        &self,
        count: usize,
        miss: R,
        ray: impl Fn(usize) -> (Vec3, Vec3, f32),
        single: impl Fn(&mut Vec<u64>, Vec3, Vec3, f32) -> R,
        step: impl FnMut(&mut Walk, &mut Vec<u64>) -> Option<R>,
        done: &mut impl FnMut(usize, R),
    ) {
        // An empty hierarchy never interleaves (see `set_interleave`), and has no hits.
        if !self.interleave {
            if self.nodes.is_empty() {
                (0..count).for_each(|i| done(i, miss));
                return;
            }
            // One look-up of the thread's stacks for the whole batch, not one per ray.
            with_stacks(|stacks| {
                let stack = &mut stacks[0];
                for i in 0..count {
                    let (o, d, t) = ray(i);
                    done(i, single(stack, o, d, t));
                }
            });
            return;
        }
        with_stacks(|stacks| self.interleaved(stacks, count, &ray, step, done));
    }

    /// Traces rays `0..count` with [`STREAM`] of them in flight: `step` advances a walk by
    /// one node or leaf and returns its result when it is over; `done` receives it. Each walk
    /// that goes on has its next node prefetched before the other walks take their steps.
    #[inline(always)]
    fn interleaved<R>(
        &self,
        stacks: &mut [Vec<u64>; STREAM],
        count: usize,
        ray: &impl Fn(usize) -> (Vec3, Vec3, f32),
        mut step: impl FnMut(&mut Walk, &mut Vec<u64>) -> Option<R>,
        done: &mut impl FnMut(usize, R),
    ) {
        // Lanes beyond `count` stay idle (`usize::MAX`); a lane whose ray ends takes the next.
        let launch = |walk: &mut Walk, stack: &mut Vec<u64>, i: usize| {
            let (o, d, t) = ray(i);
            *walk = Walk::new(o, d, t);
            stack.clear();
        };
        let mut walks: [Walk; STREAM] =
            std::array::from_fn(|_| Walk::new(Vec3::ZERO, Vec3::Z, 0.0));
        let mut index = [usize::MAX; STREAM];
        let mut next = 0;
        for (k, (walk, stack)) in walks
            .iter_mut()
            .zip(stacks.iter_mut())
            .enumerate()
            .take(count)
        {
            launch(walk, stack, k);
            index[k] = k;
            next += 1;
        }
        let mut active = next;
        while active > 0 {
            for k in 0..STREAM {
                if index[k] == usize::MAX {
                    continue;
                }
                let walk = &mut walks[k];
                let stack = &mut stacks[k];
                let Some(result) = step(walk, stack) else {
                    self.prefetch(walk.current);
                    continue;
                };
                done(index[k], result);
                if next < count {
                    launch(walk, stack, next);
                    index[k] = next;
                    next += 1;
                } else {
                    index[k] = usize::MAX;
                    active -= 1;
                }
            }
        }
    }
}
