//! Errors shared by several modules of the crate.

/// A hyper-parameter of the network ([`crate::cnn_lstm::CnnLstmConfig`]) or of training
/// ([`crate::train::TrainConfig`]) is out of range. The message names the field, its
/// value and what is accepted.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ConfigError {
    /// A dimension of the network is outside its accepted range.
    #[error("{name} = {value}: expected {min}..={max}")]
    Architecture {
        /// The field (`conv_channels`, `kernel`, `hidden` or `layers`).
        name: &'static str,
        /// Its value.
        value: usize,
        /// The smallest accepted value.
        min: usize,
        /// The largest accepted value.
        max: usize,
    },
    /// No epochs to train.
    #[error("epochs = 0: expected at least 1")]
    NoEpochs,
    /// Empty mini-batches.
    #[error("batch = 0: expected at least 1")]
    EmptyBatch,
    /// Windows shorter than two steps.
    #[error("window = {window}: expected at least 2 steps")]
    WindowTooShort {
        /// Steps per window.
        window: usize,
    },
    /// A mini-batch too large for memory: its activations are kept for
    /// backpropagation through time, a few kB per window step.
    #[error(
        "batch × window = {batch} × {window} steps: expected at most {max_steps} steps per mini-batch (the paper's 100 × 300 is 30 000)"
    )]
    BatchTooLarge {
        /// Windows per mini-batch.
        batch: usize,
        /// Steps per window.
        window: usize,
        /// The largest accepted product.
        max_steps: usize,
    },
    /// The learning rate is not in (0, 1).
    #[error("learning rate {learning_rate}: expected a value in (0, 1)")]
    LearningRate {
        /// The learning rate.
        learning_rate: f64,
    },
    /// The held-out fraction is not in [0, 0.5].
    #[error("validation fraction {val_fraction}: expected 0 to 0.5")]
    ValFraction {
        /// The fraction.
        val_fraction: f64,
    },
    /// The input noise is not in [0, 0.5].
    #[error(
        "input noise {input_noise}: expected a standard deviation of 0 to 0.5 (normalised units)"
    )]
    InputNoise {
        /// The standard deviation (normalised units).
        input_noise: f64,
    },
    /// Checkpoints every 0 epochs.
    #[error("checkpoint interval 0: expected at least 1 epoch")]
    NoCheckpointInterval,
    /// The time-scale range is out of bounds or reversed.
    #[error("time scale {min}:{max}: expected MIN:MAX with 0.5 <= MIN <= MAX <= 2")]
    TimeScale {
        /// The smallest factor.
        min: f64,
        /// The largest factor.
        max: f64,
    },
}

#[cfg(test)]
mod tests {
    use crate::cnn_lstm::CnnLstmConfig;
    use crate::train::TrainConfig;

    fn message(cfg: TrainConfig) -> String {
        cfg.validate().expect_err("out of range").to_string()
    }

    #[test]
    fn every_hyper_parameter_error_names_the_field_and_the_range() {
        let ok = TrainConfig::default();
        assert!(ok.validate().is_ok());
        let cases = [
            (
                TrainConfig {
                    architecture: CnnLstmConfig {
                        kernel: 5,
                        ..ok.architecture
                    },
                    ..ok.clone()
                },
                "kernel = 5: expected 1..=3",
            ),
            (
                TrainConfig {
                    epochs: 0,
                    ..ok.clone()
                },
                "epochs = 0: expected at least 1",
            ),
            (
                TrainConfig {
                    batch: 0,
                    ..ok.clone()
                },
                "batch = 0: expected at least 1",
            ),
            (
                TrainConfig {
                    window: 1,
                    ..ok.clone()
                },
                "window = 1: expected at least 2 steps",
            ),
            (
                TrainConfig {
                    batch: 1_000_000_000,
                    ..ok.clone()
                },
                "batch × window = 1000000000 × 300 steps: expected at most 1000000 steps per mini-batch (the paper's 100 × 300 is 30 000)",
            ),
            (
                TrainConfig {
                    learning_rate: f64::NAN,
                    ..ok.clone()
                },
                "learning rate NaN: expected a value in (0, 1)",
            ),
            (
                TrainConfig {
                    val_fraction: 0.75,
                    ..ok.clone()
                },
                "validation fraction 0.75: expected 0 to 0.5",
            ),
            (
                TrainConfig {
                    input_noise: -0.1,
                    ..ok.clone()
                },
                "input noise -0.1: expected a standard deviation of 0 to 0.5 (normalised units)",
            ),
            (
                TrainConfig {
                    checkpoint_every: 0,
                    ..ok.clone()
                },
                "checkpoint interval 0: expected at least 1 epoch",
            ),
            (
                TrainConfig {
                    time_scale: Some(crate::training_data::TimeScale([1.3, 0.9])),
                    ..ok.clone()
                },
                "time scale 1.3:0.9: expected MIN:MAX with 0.5 <= MIN <= MAX <= 2",
            ),
        ];
        for (cfg, expected) in cases {
            assert_eq!(message(cfg), expected);
        }
    }
}
