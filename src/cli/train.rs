//! `simbench train`: the CNN-LSTM on a demonstration dataset.

#![allow(rustdoc::broken_intra_doc_links)]

use super::*;

#[derive(Debug, Args)]
#[command(allow_negative_numbers = true)]
pub(super) struct TrainArgs {
    /// Demonstration dataset (from `simbench collect`).
    #[arg(long, default_value = "data/demos")]
    data: PathBuf,
    /// Model directory to write.
    #[arg(long, default_value = "out/model")]
    out: PathBuf,
    /// Epochs to reach (paper: 1500).
    #[arg(long, default_value_t = 1500)]
    epochs: usize,
    /// Seed of weight initialisation and batch draws.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Windows per mini-batch.
    #[arg(long, default_value_t = 100)]
    batch: usize,
    /// Steps per window at 50 Hz (300 = 6 s).
    #[arg(long, default_value_t = 300)]
    window: usize,
    /// Adam learning rate.
    #[arg(long, default_value_t = 1e-3)]
    lr: f64,
    /// Trailing fraction of each sequence held out for validation.
    #[arg(long, default_value_t = 0.1)]
    val_fraction: f64,
    /// Epochs between checkpoints.
    #[arg(long, default_value_t = 50)]
    checkpoint_every: usize,
    /// Gaussian noise on the normalised slave inputs of training windows (standard
    /// deviation; 0, the paper's setting, adds none).
    #[arg(long, default_value_t = 0.0)]
    input_noise: f64,
    /// What the network outputs, always decoded to the master's response 20 ms ahead:
    /// `posture-residual` (the default), joints 2 and 3 relative to the slave's now
    /// (θm − θs, θ̇m − θ̇s, τm + τs), which the policy adds back, and joint 1 the master's
    /// own; `master`, the master's response itself (the paper's); `residual`, every
    /// joint relative to the slave's (docs/learning.md).
    #[arg(long, default_value_t = policies::training_data::TargetForm::PostureResidual)]
    target: policies::training_data::TargetForm,
    /// How the frequency command enters the network: `hz` (the paper's) or `period`
    /// (1/f, which maps commands above the demonstrations closer to the range it learned).
    #[arg(long, default_value_t = policies::training_data::FreqInput::Hz)]
    freq_input: policies::training_data::FreqInput,
    /// Augmentation beyond the paper's: also train on the demonstrations with their time
    /// axis rescaled by factors from MIN to MAX (0.05 apart; velocities and the
    /// frequency label scaled alike), e.g. `0.9:1.2`; off by default.
    #[arg(long, value_name = "MIN:MAX")]
    time_scale: Option<policies::training_data::TimeScale>,
    /// Convolution channels (the paper compared 9 and 16).
    #[arg(long, default_value_t = 16)]
    conv_channels: usize,
    /// Convolution width across the joints (1–3).
    #[arg(long, default_value_t = 3)]
    kernel: usize,
    /// LSTM hidden units.
    #[arg(long, default_value_t = 50)]
    hidden: usize,
    /// LSTM layers.
    #[arg(long, default_value_t = 1)]
    layers: usize,
    /// Continue from --out/checkpoint (the same data and settings; --epochs may grow).
    #[arg(long)]
    resume: bool,
    /// Overwrite a non-empty --out.
    #[arg(long)]
    force: bool,
    /// Print the result as JSON.
    #[arg(long)]
    json: bool,
}

pub(super) fn run_train(a: TrainArgs) -> anyhow::Result<()> {
    let cfg = policies::train::TrainConfig {
        architecture: policies::cnn_lstm::CnnLstmConfig {
            conv_channels: a.conv_channels,
            kernel: a.kernel,
            hidden: a.hidden,
            layers: a.layers,
        },
        epochs: a.epochs,
        batch: a.batch,
        window: a.window,
        learning_rate: a.lr,
        seed: a.seed,
        val_fraction: a.val_fraction,
        checkpoint_every: a.checkpoint_every,
        input_noise: a.input_noise,
        target: a.target,
        freq_input: a.freq_input,
        time_scale: a.time_scale,
    };
    cfg.validate()?;
    let progress = std::io::IsTerminal::is_terminal(&std::io::stderr());
    // --force replaces the output, never the data it trains on
    if same_path(&a.out, &a.data) {
        bail!(
            "--out {} is the dataset --data names: choose another --out",
            a.out.display()
        );
    }
    // one training run into one directory at a time
    let _lock = OutLock::acquire(&a.out)?;
    let outcome = training::run(&a.data, &a.out, &cfg, a.resume, a.force, progress)?;
    let t = &outcome.model.training;
    let text = format!(
        "model in {} ({} epochs × {} batches of {}×{} steps, {:.1} s wall)\nfinal loss {:.3e} (validation {})\nloss curve: {}\n",
        a.out.display(),
        t.epochs,
        t.batches_per_epoch,
        t.batch,
        t.window,
        t.wall_s,
        t.final_train_loss,
        t.final_val_loss.map(|v| format!("{v:.3e}")).unwrap_or_else(|| "none held out".into()),
        a.out.join("loss.svg").display()
    );
    if a.json {
        emit(&format!(
            "{}\n",
            serde_json::to_string_pretty(&outcome.model)?
        ))
    } else {
        emit(&text)
    }
}
