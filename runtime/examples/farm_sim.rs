//! The farm of `crex render --mpi` simulated on more processors than the machine has
//! (`crex_runtime::farm::sim`), from the tile costs a farm run measured (`--stats FILE` of a
//! run whose workers have one thread each, so that every tile's seconds are one processor's).
//! Given the stats of several runs of the same render, each tile costs the median of its
//! runs' seconds (`sim::median_tiles`).
//!
//! ```text
//! cargo run --release -p crex-runtime --example farm_sim -- STATS.json [STATS.json ...] [P,P,...]
//! ```
//!
//! Prints one JSON object per processor count: the makespan, speed-up over one processor,
//! parallel efficiency and load balance, with the tiles handed out as the farm hands them
//! (most expensive first) and in image order, over gigabit Ethernet's message cost
//! (`MessageCost::GIGABIT`).

use crex_runtime::farm::TileStats;
use crex_runtime::farm::sim::{self, MessageCost, SimTile, simulate};

#[derive(serde::Deserialize)]
struct Stats {
    tiles: Vec<TileStats>,
    job_bytes: u64,
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (files, rest): (Vec<&String>, Vec<&String>) =
        args.iter().partition(|a| a.ends_with(".json"));
    if files.is_empty() || rest.len() > 1 {
        eprintln!("usage: farm_sim STATS.json [STATS.json ...] [P,P,...]");
        std::process::exit(2);
    }
    let processors: Vec<usize> = rest
        .first()
        .map_or("1,2,4,8,16,64", |s| s.as_str())
        .split(',')
        .map(|p| p.parse().expect("processor counts are whole numbers"))
        .collect();
    let runs: Vec<Stats> = files
        .iter()
        .map(|path| {
            let text = std::fs::read_to_string(path).unwrap_or_else(|e| {
                eprintln!("{path}: {e}");
                std::process::exit(2);
            });
            serde_json::from_str(&text).unwrap_or_else(|e| {
                eprintln!("{path}: {e}");
                std::process::exit(2);
            })
        })
        .collect();
    let job_bytes = runs[0].job_bytes;
    let tiles = sim::median_tiles(&runs.into_iter().map(|r| r.tiles).collect::<Vec<_>>())
        .unwrap_or_else(|e| {
            eprintln!("the stats are not of one render: {e}");
            std::process::exit(2);
        });
    let stats = Stats { tiles, job_bytes };
    let handed: Vec<SimTile> = stats.tiles.iter().map(sim_tile).collect();
    let mut by_index = stats.tiles.clone();
    by_index.sort_by_key(|t| t.index);
    let image_order: Vec<SimTile> = by_index.iter().map(sim_tile).collect();
    let cost = MessageCost::GIGABIT;
    for &p in &processors {
        for (order, tiles) in [("cost", &handed), ("image", &image_order)] {
            let s = simulate(tiles, p, 1, stats.job_bytes, &cost);
            println!(
                "{}",
                serde_json::json!({
                    "processors": p,
                    "order": order,
                    "tiles": tiles.len(),
                    "makespan": s.makespan,
                    "speedup": s.speedup,
                    "efficiency": s.efficiency,
                    "load_balance": s.load_balance,
                })
            );
        }
    }
}

fn sim_tile(t: &TileStats) -> SimTile {
    SimTile {
        seconds: t.seconds,
        result_bytes: t.result_bytes,
        order_bytes: t.order_bytes,
    }
}
