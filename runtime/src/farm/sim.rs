//! A discrete-event simulation of the demand-driven farm on more processors than the
//! machine has: the measured cost of every tile (seconds on one thread), the bytes of its
//! result, and a stated message cost.
//!
//! The model follows the protocol of [`super`]: the master sends the (small) job to each
//! worker in turn; every processor (one render thread) keeps one tile rendering and
//! [`super::PREFETCH`] more asked for, and asks again with each result; the master queues
//! tiles on a processor only as deep as there are tiles left per processor, holding a
//! request back until the processor has room (near the end tiles go to idle processors,
//! not into queues); it answers
//! messages one at a time in arrival order, each taking `per_message` seconds; a message
//! takes `latency` seconds plus its bytes over `bandwidth` to arrive; a processor renders its
//! tiles in the order they arrive. The farm ends when the master has taken the last result.
//! What is not modelled: the tiles' costs varying between runs and processors (the costs
//! are those measured), memory bandwidth shared between the threads of one machine.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

/// What messages cost.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MessageCost {
    /// Seconds from sending a message to its arrival, besides its bytes.
    pub latency: f64,
    /// Bytes per second of a link.
    pub bandwidth: f64,
    /// Seconds the master spends on each message it receives.
    pub per_message: f64,
}

impl MessageCost {
    /// Gigabit Ethernet under MPI: 50 µs latency, 117 MB/s, 5 µs per message at the master.
    pub const GIGABIT: MessageCost = MessageCost {
        latency: 50e-6,
        bandwidth: 117e6,
        per_message: 5e-6,
    };

    fn transfer(&self, bytes: u64) -> f64 {
        self.latency + bytes as f64 / self.bandwidth
    }
}

/// One tile as the simulation sees it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimTile {
    /// Seconds its render takes on one thread.
    pub seconds: f64,
    /// Bytes of its result message.
    pub result_bytes: u64,
    /// Bytes of the message that hands it out.
    pub order_bytes: u64,
}

/// A simulated farm render.
#[derive(Clone, Debug, PartialEq)]
pub struct Simulated {
    /// Processors (render threads) simulated.
    pub processors: usize,
    /// Seconds from the master's first job message to its taking the last result.
    pub makespan: f64,
    /// Per processor, seconds spent rendering.
    pub busy: Vec<f64>,
    /// The busiest processor's busy time over the mean.
    pub load_balance: f64,
    /// The tiles' total seconds over the makespan.
    pub speedup: f64,
    /// `speedup / processors`.
    pub efficiency: f64,
}

/// The tiles of repeated runs of one render (the same tiles, in any order), each with the
/// median of its measured seconds, in the first run's order: a tile's seconds on a shared
/// machine vary from run to run by more than the tiles differ (another process takes the core
/// for a time slice), and the median of a few runs keeps what the tile costs. Runs of other
/// tiles are an error.
pub fn median_tiles(runs: &[Vec<super::TileStats>]) -> Result<Vec<super::TileStats>, String> {
    let Some(first) = runs.first() else {
        return Err("no runs".into());
    };
    let mut by_index: Vec<Vec<f64>> = vec![Vec::new(); first.len()];
    let position = |index: u32| first.iter().position(|t| t.index == index);
    for (r, run) in runs.iter().enumerate() {
        if run.len() != first.len() {
            return Err(format!(
                "run {} has {} tiles, run 1 has {}",
                r + 1,
                run.len(),
                first.len()
            ));
        }
        for t in run {
            match position(t.index) {
                Some(k) if first[k].rect == t.rect => by_index[k].push(t.seconds),
                _ => {
                    return Err(format!(
                        "run {} has a tile {} {:?} that run 1 has not",
                        r + 1,
                        t.index,
                        t.rect
                    ));
                }
            }
        }
    }
    Ok(first
        .iter()
        .zip(by_index)
        .map(|(t, mut seconds)| {
            seconds.sort_by(f64::total_cmp);
            let n = seconds.len();
            let median = if n % 2 == 1 {
                seconds[n / 2]
            } else {
                0.5 * (seconds[n / 2 - 1] + seconds[n / 2])
            };
            super::TileStats {
                seconds: median,
                ..t.clone()
            }
        })
        .collect())
}

/// An arrival at the master.
#[derive(Debug, PartialEq)]
struct Arrival {
    time: f64,
    /// Sent order, for ties: a result is taken before the request sent after it.
    seq: u64,
    processor: usize,
    result: bool,
}

impl Eq for Arrival {}

impl Ord for Arrival {
    fn cmp(&self, other: &Self) -> Ordering {
        // The earliest first in a max-heap.
        other
            .time
            .total_cmp(&self.time)
            .then(other.seq.cmp(&self.seq))
    }
}

impl PartialOrd for Arrival {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

/// Simulates `tiles`, handed out in the given order, on `processors` render threads in
/// `workers` worker processes (the threads of a worker share its job message), with
/// `job_bytes` in the job each worker receives first.
pub fn simulate(
    tiles: &[SimTile],
    workers: usize,
    threads_per_worker: usize,
    job_bytes: u64,
    cost: &MessageCost,
) -> Simulated {
    let workers = workers.max(1);
    let threads = threads_per_worker.max(1);
    let processors = workers * threads;
    let mut heap = BinaryHeap::new();
    let mut seq = 0;
    // The job goes to each worker in turn over the master's one link.
    let job = job_bytes as f64 / cost.bandwidth;
    // Every processor's first requests, round by round (as they arrive from many workers).
    for _ in 0..=super::PREFETCH {
        for w in 0..workers {
            let arrives = (w + 1) as f64 * job + cost.latency;
            for t in 0..threads {
                heap.push(Arrival {
                    time: arrives + cost.latency,
                    seq,
                    processor: w * threads + t,
                    result: false,
                });
                seq += 1;
            }
        }
    }
    let mut busy = vec![0.0; processors];
    // When each processor finishes the tiles it has.
    let mut free = vec![0.0f64; processors];
    let mut in_flight = vec![0usize; processors];
    let mut held = vec![0usize; processors];
    let room = |next: usize, in_flight: usize| {
        in_flight < 1 + super::PREFETCH.min((tiles.len() - next) / processors)
    };
    let (mut master, mut next, mut back, mut end) = (0.0f64, 0, 0, 0.0);
    while let Some(a) = heap.pop() {
        master = master.max(a.time) + cost.per_message;
        let p = a.processor;
        let mut give = 0;
        if a.result {
            back += 1;
            end = master;
            in_flight[p] -= 1;
            if back == tiles.len() {
                break;
            }
            if held[p] > 0 && room(next, in_flight[p]) {
                held[p] -= 1;
                give = 1;
            }
        } else if next < tiles.len() {
            if room(next, in_flight[p]) {
                give = 1;
            } else {
                held[p] += 1;
            }
        }
        for _ in 0..give {
            let Some(tile) = tiles.get(next) else {
                break;
            };
            next += 1;
            in_flight[p] += 1;
            busy[p] += tile.seconds;
            let start = free[p].max(master + cost.transfer(tile.order_bytes));
            free[p] = start + tile.seconds;
            let arrives = free[p] + cost.transfer(tile.result_bytes);
            heap.push(Arrival {
                time: arrives,
                seq,
                processor: p,
                result: true,
            });
            // The next request, sent just after the result, arrives just after it.
            heap.push(Arrival {
                time: arrives + 1.0 / cost.bandwidth,
                seq: seq + 1,
                processor: p,
                result: false,
            });
            seq += 2;
        }
    }
    let total: f64 = tiles.iter().map(|t| t.seconds).sum();
    let mean = total / processors as f64;
    let load_balance = if mean > 0.0 {
        busy.iter().copied().fold(0.0, f64::max) / mean
    } else {
        1.0
    };
    let speedup = if end > 0.0 { total / end } else { 0.0 };
    Simulated {
        processors,
        makespan: end,
        busy,
        load_balance,
        speedup,
        efficiency: speedup / processors as f64,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const FREE: MessageCost = MessageCost {
        latency: 0.0,
        bandwidth: f64::INFINITY,
        per_message: 0.0,
    };

    fn tiles(costs: &[f64]) -> Vec<SimTile> {
        costs
            .iter()
            .map(|&seconds| SimTile {
                seconds,
                result_bytes: 1000,
                order_bytes: 100,
            })
            .collect()
    }

    #[test]
    fn equal_tiles_on_free_messages_divide_exactly() {
        let t = tiles(&[1.0; 64]);
        let s = simulate(&t, 16, 1, 0, &FREE);
        assert_eq!(s.makespan, 4.0);
        assert_eq!(s.efficiency, 1.0);
        assert_eq!(s.load_balance, 1.0);
        assert!(s.busy.iter().all(|&b| b == 4.0));
    }

    #[test]
    fn one_expensive_tile_bounds_the_makespan() {
        let mut costs = vec![0.01; 100];
        costs[0] = 5.0;
        let s = simulate(&tiles(&costs), 8, 1, 0, &FREE);
        assert!(s.makespan >= 5.0);
        assert!(s.efficiency < 0.2, "{s:?}");
        // Handed out first, the expensive tile runs beside all the cheap ones; only the
        // tiles queued behind it on its processor (the prefetch) wait for it.
        assert!(
            s.makespan <= 5.0 + super::super::PREFETCH as f64 * 0.01 + 1e-9,
            "{s:?}"
        );
        costs.rotate_left(1);
        let late = simulate(&tiles(&costs), 8, 1, 0, &FREE);
        assert!(late.makespan > s.makespan, "{late:?} against {s:?}");
    }

    #[test]
    fn a_queued_tile_hides_the_round_trip_to_the_master() {
        // A round trip of 80% of a tile: without a tile queued, every tile would wait for its
        // order; with one queued, the processor renders back to back after the first.
        let slow = MessageCost {
            latency: 0.004,
            ..FREE
        };
        let s = simulate(&tiles(&[0.01; 40]), 1, 1, 0, &slow);
        // The first order's way there and the last result's way back, nothing between.
        assert!(s.makespan <= 40.0 * 0.01 + 4.0 * 0.004 + 1e-9, "{s:?}");
        assert!(s.efficiency > 0.95, "{s:?}");
    }

    #[test]
    fn message_costs_only_lengthen_the_render() {
        let t = tiles(&[0.002; 500]);
        let free = simulate(&t, 16, 1, 10_000, &FREE);
        let gigabit = simulate(&t, 16, 1, 10_000, &MessageCost::GIGABIT);
        assert!(gigabit.makespan > free.makespan);
        assert!(gigabit.efficiency < free.efficiency);
        // A master that takes longer per message than a tile takes to render is the
        // bottleneck: the makespan is at least its work.
        let slow = MessageCost {
            per_message: 0.01,
            ..FREE
        };
        let s = simulate(&t, 16, 1, 0, &slow);
        assert!(s.makespan >= 2.0 * 500.0 * 0.01 - 1e-9, "{s:?}");
    }

    #[test]
    fn threads_of_a_worker_count_as_processors() {
        let t = tiles(&[1.0; 12]);
        let a = simulate(&t, 2, 2, 0, &FREE);
        let b = simulate(&t, 4, 1, 0, &FREE);
        assert_eq!(a.processors, 4);
        assert_eq!(a.makespan, b.makespan);
    }

    fn stat(index: u32, x: u32, seconds: f64) -> super::super::TileStats {
        super::super::TileStats {
            index,
            rect: (x, 0, 4, 4),
            rank: 1,
            started: 0.0,
            seconds,
            predicted: 1.0,
            rays: 0,
            result_bytes: 0,
            order_bytes: 0,
        }
    }

    #[test]
    fn the_median_of_runs_drops_a_slow_outlier_per_tile() {
        let runs = vec![
            vec![stat(0, 0, 1.0), stat(1, 4, 2.0)],
            vec![stat(1, 4, 2.2), stat(0, 0, 9.0)],
            vec![stat(0, 0, 1.1), stat(1, 4, 2.1)],
        ];
        let m = super::median_tiles(&runs).unwrap();
        assert_eq!(m.iter().map(|t| t.index).collect::<Vec<_>>(), [0, 1]);
        assert_eq!(m[0].seconds, 1.1);
        assert_eq!(m[1].seconds, 2.1);
        let two = super::median_tiles(&runs[..2]).unwrap();
        assert_eq!(two[0].seconds, 5.0);
        let other = vec![vec![stat(0, 0, 1.0)], vec![stat(0, 8, 1.0)]];
        assert!(super::median_tiles(&other).is_err());
        assert!(
            super::median_tiles(
                &runs[..1]
                    .iter()
                    .map(|r| r[..1].to_vec())
                    .chain([runs[1].clone()])
                    .collect::<Vec<_>>()
            )
            .is_err()
        );
        assert!(super::median_tiles(&[]).is_err());
    }
}
