//! `simbench bench`: the loop's, a training batch's and a policy step's speed.

#![allow(rustdoc::broken_intra_doc_links)]

use super::*;

#[derive(Debug, Args)]
#[command(allow_negative_numbers = true)]
pub(super) struct BenchArgs {
    /// What to time: the simulated bilateral loop, a training mini-batch, a policy
    /// step, or all of them with the machine they ran on (and PyTorch's training
    /// mini-batch beside ours, when PyTorch is installed).
    #[arg(long, value_enum, default_value = "sim")]
    what: BenchWhat,
    /// Timed mini-batches (--what train).
    #[arg(long, default_value_t = 5)]
    reps: usize,
    /// Also time Candle's stock LSTM (slow: seconds per mini-batch).
    #[arg(long)]
    stock: bool,
    #[command(flatten)]
    device: DeviceArg,
    /// Simulated seconds to run.
    #[arg(long, default_value_t = 20.0)]
    duration_s: f64,
    /// Time this model directory's policy (--what policy; e.g. the shipped ensemble)
    /// instead of a freshly initialised network of the default shape.
    #[arg(long)]
    model: Option<PathBuf>,
    /// Print the result as JSON on stdout.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub(super) enum BenchWhat {
    /// The two-arm bilateral loop at 1 kHz.
    Sim,
    /// One training mini-batch of 100 × 300 steps (forward, backward, Adam).
    Train,
    /// One 20 ms policy step on one core.
    Policy,
    /// Every figure above, the machine, the shipped ensemble's step, a whole `erase`
    /// trial, and the anchors when they can run: MuJoCo's step of the same rig
    /// (`scripts/bench_mujoco.py`) and PyTorch's mini-batch (`scripts/bench_pytorch.py`).
    All,
}

pub(super) fn run_bench(args: BenchArgs) -> anyhow::Result<()> {
    let parts = match args.what {
        BenchWhat::Sim => vec![bench_sim(&args)?],
        BenchWhat::Train => vec![bench_train(&args)?],
        BenchWhat::Policy => vec![bench_policy(args.model.as_deref())?],
        BenchWhat::All => {
            let sim = bench_sim(&args)?;
            let tick_us = sim.1["us_per_tick"].as_f64().unwrap_or(f64::NAN);
            vec![
                ("machine", machine(), machine_text()),
                sim,
                mujoco_anchor(tick_us),
                bench_policy(None)?,
                bench_policy(Some(&experiments::task::default_model_dir()))?,
                bench_trial()?,
                bench_train(&args)?,
                pytorch_anchor(&args),
            ]
        }
    };
    if args.json {
        let v: serde_json::Map<String, serde_json::Value> = parts
            .into_iter()
            .map(|(k, v, _)| (k.to_owned(), v))
            .collect();
        // one figure alone prints as before: its own object
        let out = if args.what == BenchWhat::All {
            serde_json::Value::Object(v)
        } else {
            v.into_iter().next().map(|(_, v)| v).unwrap_or_default()
        };
        emit(&format!("{}\n", serde_json::to_string_pretty(&out)?))
    } else {
        emit(&parts.into_iter().map(|(_, _, t)| t).collect::<String>())
    }
}

/// One benchmark's result: its key in `--json`, the JSON, the text.
type Part = (&'static str, serde_json::Value, String);

/// The machine the figures ran on: CPU model, logical cores, OS.
fn machine() -> serde_json::Value {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|m| m.trim().to_owned())
        })
        .unwrap_or_else(|| "unknown".into());
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    serde_json::json!({
        "cpu": cpu,
        "logical_cores": cores,
        "os": std::env::consts::OS,
        "arch": std::env::consts::ARCH,
        "simbench": env!("CARGO_PKG_VERSION"),
    })
}

fn machine_text() -> String {
    let m = machine();
    format!(
        "machine: {} ({} logical cores, {} {}), simbench {}\n",
        m["cpu"].as_str().unwrap_or("unknown"),
        m["logical_cores"],
        m["os"].as_str().unwrap_or(""),
        m["arch"].as_str().unwrap_or(""),
        m["simbench"].as_str().unwrap_or("")
    )
}

fn bench_sim(args: &BenchArgs) -> anyhow::Result<Part> {
    if !(args.duration_s > 0.0 && args.duration_s <= 3600.0) {
        bail!("--duration-s {}: expected (0, 3600] s", args.duration_s);
    }
    let device = args.device.load()?;
    let r = experiments::bench::bilateral_loop(&device, args.duration_s)?;
    let text = format!(
        "two-arm bilateral loop: {:.1} simulated s in {:.2} wall s on one core = {:.0}× real time ({:.1} µs per 1 ms tick)\n",
        r.simulated_s, r.wall_s, r.real_time_factor, r.us_per_tick
    );
    Ok(("sim", serde_json::to_value(&r)?, text))
}

/// A whole default `erase` trial of the shipped model in this process (model load,
/// rig, 15 s of simulation; process start excluded), the best of three.
fn bench_trial() -> anyhow::Result<Part> {
    let scenario = sim::Scenario::load(&experiments::task::scenarios_dir().join("erase.toml"))?;
    let device = sim::DeviceParams::load(&sim::assets_dir().join("touch.toml"))?;
    let policy = experiments::task::PolicyChoice::Nn(experiments::task::default_model_dir());
    let mut best = f64::INFINITY;
    for _ in 0..3 {
        let cache = experiments::task::DriverCache::for_policies([&policy]);
        let t = std::time::Instant::now();
        experiments::task::run(
            &scenario,
            &device,
            &policy,
            experiments::task::ScriptParams {
                amplitude_rad: experiments::STROKE_AMPLITUDE_RAD,
                press_force_n: 0.5,
            },
            0,
            &cache,
            &mut experiments::observe::Unobserved,
        )?;
        best = best.min(t.elapsed().as_secs_f64());
    }
    let text = format!(
        "one erasing trial of the shipped model ({:.0} s simulated, model load included, process start not): {best:.3} s wall (best of 3; target with process start < 0.15 s)\n",
        scenario.duration_s()
    );
    Ok((
        "trial",
        serde_json::json!({ "wall_s": best, "simulated_s": scenario.duration_s() }),
        text,
    ))
}

/// Runs `scripts/NAME` with `args`; its stdout, or why it could not run (the script is
/// missing, python3 or the library it imports is not installed, it failed).
fn python_script(name: &str, args: &[String]) -> Result<String, String> {
    let script = sim::build_root().join("scripts").join(name);
    if !script.is_file() {
        return Err(format!("{} is not here", script.display()));
    }
    match std::process::Command::new("python3")
        .arg(&script)
        .args(args)
        .output()
    {
        Ok(o) if o.status.success() => Ok(String::from_utf8_lossy(&o.stdout).into_owned()),
        Ok(o) => Err(String::from_utf8_lossy(&o.stderr)
            .lines()
            .last()
            .unwrap_or("it failed")
            .to_owned()),
        Err(e) => Err(format!("python3: {e}")),
    }
}

/// `scripts/bench_pytorch.py` at the same thread count, when PyTorch and the script
/// are here; otherwise why not.
fn pytorch_anchor(args: &BenchArgs) -> Part {
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let run = python_script(
        "bench_pytorch.py",
        &[
            "--threads".into(),
            threads.to_string(),
            "--reps".into(),
            args.reps.to_string(),
        ],
    );
    match run {
        Ok(text) => (
            "pytorch",
            serde_json::json!({ "output": text }),
            format!("PyTorch anchor (scripts/bench_pytorch.py, {threads} threads):\n{text}"),
        ),
        Err(why) => (
            "pytorch",
            serde_json::json!({ "skipped": why }),
            format!("PyTorch anchor: skipped ({why})\n"),
        ),
    }
}

/// `scripts/bench_mujoco.py`, MuJoCo's bare step of the same two-arm rig, beside our
/// bilateral tick of `tick_us` measured in this run; when MuJoCo is here.
fn mujoco_anchor(tick_us: f64) -> Part {
    let parsed = python_script("bench_mujoco.py", &["--json".into()]).and_then(|out| {
        serde_json::from_str::<serde_json::Value>(out.trim())
            .map_err(|e| format!("bench_mujoco.py printed no JSON: {e}"))
    });
    match parsed {
        Ok(v) => {
            let best = v["best_us"].as_f64().unwrap_or(f64::NAN);
            let text = format!(
                "MuJoCo anchor (scripts/bench_mujoco.py, mujoco {}): bare mj_step of the two-arm rig {best:.2} µs (best of 3); our bilateral tick {tick_us:.2} µs = {:.2}× MuJoCo's step time (target ≤ 0.5)\n",
                v["mujoco"].as_str().unwrap_or("?"),
                tick_us / best
            );
            let mut json = v;
            json["simbench_tick_us"] = serde_json::json!(tick_us);
            json["tick_over_mujoco_step"] = serde_json::json!(tick_us / best);
            ("mujoco", json, text)
        }
        Err(why) => (
            "mujoco",
            serde_json::json!({ "skipped": why }),
            format!("MuJoCo anchor: skipped ({why})\n"),
        ),
    }
}

fn bench_train(args: &BenchArgs) -> anyhow::Result<Part> {
    use policies::cnn_lstm::{CnnLstmConfig, LstmImpl};
    if args.reps == 0 {
        bail!("--reps 0: expected at least one timed mini-batch");
    }
    let threads = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);
    let shapes = [
        CnnLstmConfig::default(),
        CnnLstmConfig {
            hidden: 64,
            layers: 2,
            ..CnnLstmConfig::default()
        },
    ];
    let mut rows = Vec::new();
    for cfg in shapes {
        rows.push((
            cfg,
            policies::bench::training_batch(cfg, LstmImpl::Fused, 100, 300, args.reps)?,
        ));
        if args.stock {
            rows.push((
                cfg,
                policies::bench::training_batch(cfg, LstmImpl::CandleNn, 100, 300, 1)?,
            ));
        }
    }
    let peak_mib = experiments::bench::peak_rss_mib();
    // paper scale: 1500 epochs of ⌈(21 × 20 sequences × 675 training steps) / (100 × 300)⌉ batches
    let batches = 1500.0 * (21.0f64 * 20.0 * 675.0 / 30000.0).ceil();
    let v: Vec<_> = rows
        .iter()
        .map(|(c, t)| serde_json::json!({ "architecture": c, "timing": t, "paper_scale_min": batches * t.total_ms / 60e3 }))
        .collect();
    let json = serde_json::json!({ "threads": threads, "peak_rss_mib": peak_mib, "runs": v });
    let mut text = format!(
        "training mini-batch 100 × 300 steps, {threads} threads (medians; best: the fastest batch)\n{:<24} {:>10} {:>9} {:>10} {:>8} {:>9} {:>8} {:>11} {:>14}\n",
        "network", "lstm", "fwd ms", "bwd ms", "adam ms", "total ms", "best ms", "samples/s", "1500 epochs"
    );
    for (c, t) in &rows {
        text += &format!(
            "{:<24} {:>10} {:>9.1} {:>10.1} {:>8.1} {:>9.1} {:>8.1} {:>11.0} {:>10.1} min\n",
            format!("CNN({})+LSTM({}×{})", c.conv_channels, c.hidden, c.layers),
            t.lstm,
            t.forward_ms,
            t.backward_ms,
            t.update_ms,
            t.total_ms,
            t.best_ms,
            t.samples_per_s,
            batches * t.total_ms / 60e3
        );
    }
    text += &format!("peak resident memory {peak_mib:.0} MiB\n");
    Ok(("train", json, text))
}

/// One policy step: of the model in `model`, or of a freshly initialised network of
/// the default shape.
fn bench_policy(model: Option<&std::path::Path>) -> anyhow::Result<Part> {
    const STEPS: usize = 20_000;
    let (t, what, key) = match model {
        Some(dir) => {
            let mut p = policies::model::CnnLstmPolicy::load(dir)
                .with_context(|| format!("loading the model in {}", dir.display()))?;
            let what = format!("{}, {} network(s)", dir.display(), p.members());
            (
                policies::bench::policy_step(&mut p, STEPS),
                what,
                "policy_model",
            )
        }
        None => (
            policies::bench::inference_step(policies::cnn_lstm::CnnLstmConfig::default(), STEPS),
            "CNN(16)+LSTM(50)".to_string(),
            "policy",
        ),
    };
    let t = t?;
    let text = format!(
        "policy step ({what}, one 20 ms step, {} steps): p50 {:.1} µs, p99 {:.1} µs, max {:.1} µs (budget 20 ms, target p99 < 100 µs); {} read system calls per step\n",
        t.steps,
        t.p50_us,
        t.p99_us,
        t.max_us,
        t.read_syscalls_per_step
            .map_or("unknown".to_string(), |r| format!("{r:.2}"))
    );
    Ok((key, serde_json::to_value(&t)?, text))
}
