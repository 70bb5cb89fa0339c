//! `crex render --mpi`: the farm under `mpirun` (with the `mpi` feature) — its image is the
//! single-process image bit for bit, a worker's failure or other inputs stop it with the
//! rank named and nothing written, a killed rank leaves no output; and without the feature
//! `--mpi` says how to build with it.

mod common;

use common::{crex, stderr, tmp};

#[cfg(not(feature = "mpi"))]
#[test]
fn without_the_feature_mpi_says_how_to_build_with_it() {
    let out = tmp("farm", "no-mpi.png");
    let o = crex(&[
        "render",
        "--size",
        "8x8",
        "--spp",
        "1",
        "--mpi",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--features mpi"), "{}", stderr(&o));
    assert!(!out.exists());
}

#[cfg(feature = "mpi")]
mod mpi {
    use super::*;
    use std::path::Path;
    use std::process::{Command, Output};
    use std::time::{Duration, Instant};

    const CREX: &str = env!("CARGO_BIN_EXE_crex");

    fn mpirun() -> Command {
        let mut c = Command::new("mpirun");
        // Root in a container, more ranks than cores: both are this test's setting, not an
        // error.
        c.args([
            "--allow-run-as-root",
            "--oversubscribe",
            "--bind-to",
            "none",
        ]);
        c
    }

    /// `mpirun` with one application context per `(ranks, args)`: the same command on every
    /// rank, or (MPMD) another one on some.
    fn run(contexts: &[(u32, Vec<String>)]) -> Output {
        let mut c = mpirun();
        for (i, (n, args)) in contexts.iter().enumerate() {
            if i > 0 {
                c.arg(":");
            }
            c.args(["-np", &n.to_string(), CREX]).args(args);
        }
        c.output()
            .expect("mpirun runs (install OpenMPI: see .ci/run)")
    }

    fn render_args(out: &Path, extra: &[&str]) -> Vec<String> {
        let mut a: Vec<String> = [
            "render",
            "--scene",
            "cbox-spheres",
            "--crex",
            "TTM{RSGDTTRSG}",
            "--importance",
            "saliency",
            "--rpp",
            "1..6",
            "--size",
            "64x48",
            "--seed",
            "9",
            "--threads",
            "1",
            "-o",
            out.to_str().unwrap(),
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        a.extend(extra.iter().map(|s| s.to_string()));
        a
    }

    fn no_outputs_in(dir: &Path) {
        let left: Vec<_> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert!(left.is_empty(), "files written by a failed farm: {left:?}");
    }

    #[test]
    fn three_ranks_render_the_single_process_image_bit_for_bit() {
        let alone = tmp("farm", "alone.exr");
        let o = crex(
            &render_args(&alone, &["--quiet"])
                .iter()
                .map(String::as_str)
                .collect::<Vec<_>>(),
        );
        assert!(o.status.success(), "{}", stderr(&o));
        for tiles in ["fixed:16", "balanced:13"] {
            let farmed = tmp("farm", &format!("farmed-{tiles}.exr"));
            let stats = tmp("farm", &format!("stats-{tiles}.json"));
            let o = run(&[(
                3,
                render_args(
                    &farmed,
                    &[
                        "--mpi",
                        "--tiles",
                        tiles,
                        "--stats",
                        stats.to_str().unwrap(),
                    ],
                ),
            )]);
            assert!(o.status.success(), "{tiles}: {}", stderr(&o));
            assert_eq!(
                std::fs::read(&alone).unwrap(),
                std::fs::read(&farmed).unwrap(),
                "{tiles}: the farm's image differs from the single-process one"
            );
            let s: serde_json::Value =
                serde_json::from_slice(&std::fs::read(&stats).unwrap()).unwrap();
            assert_eq!(s["ranks"], 3);
            let workers = s["workers"].as_array().unwrap();
            assert_eq!(workers.len(), 2);
            let tiles_done: u64 = workers.iter().map(|w| w["tiles"].as_u64().unwrap()).sum();
            let expected = if tiles == "fixed:16" { 4 * 3 } else { 13 };
            assert_eq!(tiles_done, expected, "{tiles}");
            assert_eq!(s["tiles"].as_array().unwrap().len() as u64, expected);
            assert!(s["load_balance"].as_f64().unwrap() >= 1.0);
            assert!(stderr(&o).contains("farm: 2 workers"), "{}", stderr(&o));
        }
    }

    /// `--master-threads 1` on 2 ranks: the master renders tiles as rank 0 beside its one
    /// worker, with the guided tiles, and the image is the single-process one; too many
    /// threads are refused before anything runs.
    #[test]
    fn a_master_with_threads_renders_tiles_as_rank_0() {
        let alone = tmp("farm", "own-alone.exr");
        let o = crex(
            &render_args(&alone, &["--quiet", "--tiles", "guided:40"])
                .iter()
                .map(String::as_str)
                .collect::<Vec<_>>(),
        );
        assert!(o.status.success(), "{}", stderr(&o));
        let farmed = tmp("farm", "own-farmed.exr");
        let stats = tmp("farm", "own-stats.json");
        let o = run(&[(
            2,
            render_args(
                &farmed,
                &[
                    "--mpi",
                    "--master-threads",
                    "1",
                    "--tiles",
                    "guided:40",
                    "--stats",
                    stats.to_str().unwrap(),
                ],
            ),
        )]);
        assert!(o.status.success(), "{}", stderr(&o));
        assert_eq!(
            std::fs::read(&alone).unwrap(),
            std::fs::read(&farmed).unwrap(),
            "the farm's image differs from the single-process one"
        );
        let s: serde_json::Value = serde_json::from_slice(&std::fs::read(&stats).unwrap()).unwrap();
        let ranks: Vec<u64> = s["workers"]
            .as_array()
            .unwrap()
            .iter()
            .map(|w| w["rank"].as_u64().unwrap())
            .collect();
        assert_eq!(ranks, [1, 0]);
        let tiles = s["tiles"].as_array().unwrap();
        assert!(tiles.len() <= 40 && tiles.len() >= 30, "{}", tiles.len());
        // Handed out most expensive first; guided tiles of halving cost end with the
        // cheapest, several times cheaper than the first.
        let predicted: Vec<f64> = tiles
            .iter()
            .map(|t| t["predicted"].as_f64().unwrap())
            .collect();
        assert!(predicted.windows(2).all(|p| p[0] >= p[1]));
        assert!(
            predicted[0] > 3.0 * predicted[predicted.len() - 1],
            "{predicted:?}"
        );

        let dir = tmp("farm", "own-refused");
        std::fs::create_dir_all(&dir).unwrap();
        let o = run(&[(
            2,
            render_args(
                &dir.join("out.exr"),
                &["--mpi", "--master-threads", "100000000"],
            ),
        )]);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(
            stderr(&o).contains("--master-threads 100000000"),
            "{}",
            stderr(&o)
        );
        no_outputs_in(&dir);
    }

    #[test]
    fn a_farm_with_the_irradiance_cache_renders_the_cached_image_bit_for_bit() {
        let cache = ["--irradiance-cache", "0.3", "--crex", "(DGSTRM)*"];
        let alone = tmp("farm", "cached-alone.exr");
        let mut args = render_args(&alone, &["--quiet"]);
        let crex_at = args.iter().position(|a| a == "--crex").unwrap();
        args.drain(crex_at..crex_at + 2);
        args.extend(cache.iter().map(|s| s.to_string()));
        let o = crex(&args.iter().map(String::as_str).collect::<Vec<_>>());
        assert!(o.status.success(), "{}", stderr(&o));
        let farmed = tmp("farm", "cached-farmed.exr");
        let mut args = render_args(&farmed, &["--mpi"]);
        args.drain(crex_at..crex_at + 2);
        args.extend(cache.iter().map(|s| s.to_string()));
        let o = run(&[(3, args)]);
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(stderr(&o).contains("irradiance cache: "), "{}", stderr(&o));
        assert_eq!(
            std::fs::read(&alone).unwrap(),
            std::fs::read(&farmed).unwrap(),
            "the cached farm's image differs from the cached single-process one"
        );
    }

    #[test]
    fn a_rank_bound_to_fewer_cores_than_its_threads_is_warned_of() {
        if std::thread::available_parallelism().map_or(1, |n| n.get()) < 2 {
            // One rank per core is the binding that leaves a rank one core.
            return;
        }
        let out = tmp("farm", "bound.exr");
        let mut c = Command::new("mpirun");
        c.args(["--allow-run-as-root", "--bind-to", "core", "-np", "2", CREX])
            .args(render_args(&out, &["--mpi"]));
        let threads = c.get_args().position(|a| a == "--threads").unwrap();
        let mut args: Vec<String> = c
            .get_args()
            .map(|a| a.to_string_lossy().into_owned())
            .collect();
        args[threads + 1] = "2".into();
        let o = Command::new("mpirun").args(&args).output().unwrap();
        assert!(o.status.success(), "{}", stderr(&o));
        let e = stderr(&o);
        assert!(
            e.contains("warning: --mpi: rank 1 renders on 2 threads but may run on 1 core only"),
            "{e}"
        );
    }

    #[test]
    fn a_worker_that_cannot_load_the_scene_is_named_and_nothing_is_written() {
        let dir = tmp("farm", "missing");
        std::fs::create_dir_all(&dir).unwrap();
        let out = dir.join("out.png");
        let mut worker = render_args(&out, &["--mpi"]);
        let scene = worker.iter().position(|a| a == "--scene").unwrap() + 1;
        worker[scene] = "only-on-the-master.toml".into();
        let o = run(&[(1, render_args(&out, &["--mpi"])), (2, worker)]);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        let e = stderr(&o);
        assert!(e.contains("--mpi: rank 1: "), "{e}");
        assert!(e.contains("only-on-the-master.toml"), "{e}");
        no_outputs_in(&dir);
    }

    #[test]
    fn ranks_with_other_inputs_are_refused_before_rendering() {
        let dir = tmp("farm", "mismatch");
        std::fs::create_dir_all(&dir).unwrap();
        let out = dir.join("out.exr");
        let master = render_args(&out, &["--mpi"]);
        for (flag, value) in [
            ("--seed", "10"),
            ("--crex", "TTM{RSGD}"),
            ("--scene", "cbox"),
        ] {
            let mut other = master.clone();
            let i = other.iter().position(|a| a == flag).unwrap() + 1;
            other[i] = value.into();
            let o = run(&[(2, master.clone()), (1, other)]);
            assert_eq!(o.status.code(), Some(2), "{flag}: {}", stderr(&o));
            assert!(
                stderr(&o).contains("rank 2 has other inputs than rank 0"),
                "{flag}: {}",
                stderr(&o)
            );
            no_outputs_in(&dir);
        }
    }

    /// The processes of this binary whose environment says they are MPI rank `rank` and
    /// whose command line names `output` (other tests run farms at the same time).
    fn pids_of_rank(rank: u32, output: &Path) -> Vec<u32> {
        let output = output.to_str().unwrap().as_bytes();
        let want = format!("OMPI_COMM_WORLD_RANK={rank}");
        std::fs::read_dir("/proc")
            .unwrap()
            .filter_map(|e| e.ok()?.file_name().to_str()?.parse::<u32>().ok())
            .filter(|pid| {
                let exe = std::fs::read_link(format!("/proc/{pid}/exe")).ok();
                let ours = exe.is_some_and(|e| e == Path::new(CREX));
                let mine = std::fs::read(format!("/proc/{pid}/cmdline"))
                    .is_ok_and(|cmd| cmd.split(|&b| b == 0).any(|a| a == output));
                ours && mine
                    && std::fs::read(format!("/proc/{pid}/environ"))
                        .is_ok_and(|env| env.split(|&b| b == 0).any(|v| v == want.as_bytes()))
            })
            .collect()
    }

    /// User and system CPU time of a process, in clock ticks (100 per second on Linux).
    fn cpu_ticks(pid: u32) -> u64 {
        let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap_or_default();
        // The fields after the command name, which is in parentheses: utime and stime are
        // the 12th and 13th of them.
        let after = stat.rsplit(')').next().unwrap_or("");
        let f: Vec<&str> = after.split_whitespace().collect();
        let tick = |i: usize| f.get(i).and_then(|v| v.parse::<u64>().ok()).unwrap_or(0);
        tick(11) + tick(12)
    }

    #[test]
    fn a_killed_worker_ends_the_job_without_an_image() {
        let dir = tmp("farm", "killed");
        std::fs::create_dir_all(&dir).unwrap();
        let out = dir.join("out.exr");
        // Long enough to be killed in the middle: about a second per worker thread.
        let mut args = render_args(&out, &["--mpi"]);
        let rpp = args.iter().position(|a| a == "1..6").unwrap();
        args[rpp] = "64..128".into();
        let size = args.iter().position(|a| a == "64x48").unwrap();
        args[size] = "320x240".into();
        let child = mpirun()
            .args(["-np", "3", CREX])
            .args(&args)
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        let start = Instant::now();
        let victim = loop {
            let pids = pids_of_rank(1, &out);
            if let Some(&pid) = pids.first() {
                break pid;
            }
            assert!(
                start.elapsed() < Duration::from_secs(30),
                "rank 1 never started"
            );
            std::thread::sleep(Duration::from_millis(5));
        };
        // Kill it once it is rendering tiles: a worker uses the CPU only then (it sleeps
        // while it waits for the master), so wait for a few tenths of a second of its CPU
        // time.
        while cpu_ticks(victim) < 30 {
            assert!(
                start.elapsed() < Duration::from_secs(60),
                "rank 1 never rendered"
            );
            std::thread::sleep(Duration::from_millis(5));
        }
        let killed = Command::new("kill")
            .args(["-9", &victim.to_string()])
            .status()
            .unwrap();
        assert!(killed.success());
        let o = child.wait_with_output().unwrap();
        let e = stderr(&o);
        assert!(!o.status.success(), "{e}");
        // mpirun names the rank that died; the master, stopped, names the tiles it had.
        assert!(e.contains("rank 1"), "{e}");
        assert!(
            e.contains("the farm was waiting for tiles: rank 1 had tile"),
            "{e}"
        );
        no_outputs_in(&dir);
    }

    /// Large tiles make large messages both ways: orders of a tile's map and budget from the
    /// master, results of its film from the workers. Standard MPI sends of such messages
    /// wait for their receiver, so a master handing out a tile while a worker returns one
    /// would wait on each other for ever unless a send takes in what arrives meanwhile.
    /// The farm must finish (within a deadline, or the test fails rather than hangs) with
    /// the single-process image.
    #[test]
    fn large_tiles_both_ways_at_once_do_not_deadlock_the_farm() {
        let dir = tmp("farm", "large");
        std::fs::create_dir_all(&dir).unwrap();
        let alone = dir.join("alone.exr");
        let farmed = dir.join("farmed.exr");
        let large = |out: &Path| {
            let mut a = render_args(out, &["--tiles", "fixed:96"]);
            for (from, to) in [
                ("64x48", "576x384"),
                ("1..6", "1..2"),
                ("TTM{RSGDTTRSG}", "D"),
            ] {
                let at = a.iter().position(|v| v == from).unwrap();
                a[at] = to.into();
            }
            a
        };
        let o = crex(&large(&alone).iter().map(String::as_str).collect::<Vec<_>>());
        assert!(o.status.success(), "{}", stderr(&o));
        let mut args = large(&farmed);
        args.push("--mpi".into());
        let mut child = mpirun()
            .args(["-np", "3", CREX])
            .args(&args)
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        let start = Instant::now();
        let status = loop {
            if let Some(status) = child.try_wait().unwrap() {
                break status;
            }
            if start.elapsed() > Duration::from_secs(120) {
                let _ = child.kill();
                let _ = Command::new("pkill")
                    .args(["-9", "-f", farmed.to_str().unwrap()])
                    .status();
                panic!("the farm of large tiles did not finish in 120 s: deadlocked");
            }
            std::thread::sleep(Duration::from_millis(20));
        };
        assert!(status.success());
        assert_eq!(
            std::fs::read(&alone).unwrap(),
            std::fs::read(&farmed).unwrap(),
            "the farm's image differs from the single-process one"
        );
    }
}
