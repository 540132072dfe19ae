//! `simbench augment`: a dataset's demonstrations replayed on the slave at other speeds,
//! the successful replays added as teacher data labelled by their measured frequency.

#![allow(rustdoc::broken_intra_doc_links)]

use super::*;

#[derive(Debug, Args)]
pub(super) struct AugmentArgs {
    /// The person's demonstrations (a dataset written by `simbench collect`).
    #[arg(long, default_value = "data/demos")]
    data: PathBuf,
    /// Dataset directory to create: the demonstrations and the successful replays.
    #[arg(long)]
    out: PathBuf,
    /// Overwrite an existing dataset in --out.
    #[arg(long)]
    force: bool,
    /// Frequencies to replay at [Hz], comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "2.0,2.2,2.4,2.6")]
    targets_hz: Vec<f64>,
    /// At each height and target, replay this many demonstrations: those whose labels
    /// lie nearest the target.
    #[arg(long, default_value_t = 1)]
    nearest: usize,
    #[command(flatten)]
    jobs: JobsArg,
    #[command(flatten)]
    device: DeviceArg,
}

pub(super) fn run_augment(args: AugmentArgs) -> anyhow::Result<()> {
    limits::FREQ_HZ.check_all("--targets-hz", &args.targets_hz)?;
    if args.targets_hz.is_empty() {
        bail!("--targets-hz: expected at least one frequency");
    }
    if args.nearest == 0 {
        bail!("--nearest 0: expected at least one demonstration per height and target");
    }
    if args.out == args.data {
        bail!(
            "--out {}: the same directory as --data; expected a new dataset directory",
            args.out.display()
        );
    }
    // checked before the output is claimed, so a refused run leaves no directory
    experiments::augment::demonstrations(&args.data)?;
    let _lock = OutLock::acquire(&args.out)?;
    let jobs = args.jobs.get()?;
    let device = args.device.load()?;
    let progress = crate::progress::Bar::new(
        "augment {bar:30} {pos}/{len} replays  {elapsed_precise} (eta {eta})",
    );
    let start = std::time::Instant::now();
    let plan = experiments::augment::ReplayPlan {
        targets_hz: args.targets_hz.clone(),
        nearest: args.nearest,
    };
    let (manifest, results) = experiments::augment::replay_augment(
        &args.data, &device, &plan, &args.out, args.force, jobs, &progress,
    )?;
    let kept = results.iter().filter(|r| r.kept).count();
    let mut text = format!(
        "{} episodes in {} ({} demonstrations, {kept} of {} replays kept; {:.1} s wall)\n{:>14} {:>8} {:>10} {:>8} {:>8}\n",
        manifest.episodes.len(),
        args.out.display(),
        manifest.episodes.len() - kept,
        results.len(),
        start.elapsed().as_secs_f64(),
        "replay of",
        "height",
        "target Hz",
        "label Hz",
        "erased",
    );
    for r in &results {
        let e = &r.entry;
        let get = |k: &str| e.extra.get(k).and_then(|v| v.as_f64()).unwrap_or(f64::NAN);
        let of = e
            .extra
            .get("replay_of")
            .and_then(|v| v.as_str())
            .unwrap_or("?");
        let left = e.extra.get("left_work_area").and_then(|v| v.as_bool()) == Some(true);
        text += &format!(
            "{:>14} {:>6.1}cm {:>10.2} {:>8.3} {:>7.1}% {}\n",
            of.trim_end_matches(".parquet"),
            100.0 * e.height_m,
            e.freq_cmd_hz,
            e.label_freq_hz,
            100.0 * get("erased_fraction"),
            match (r.kept, left) {
                (true, _) => "kept",
                (false, true) => "left the paper: not kept",
                (false, false) => "erased too little: not kept",
            }
        );
    }
    emit(&text)
}
