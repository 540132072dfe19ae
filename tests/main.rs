//! End-to-end tests of the `simbench` binary (one integration-test binary, by design;
//! `--backend touch` over the stand-in library has its own, `tests/touch_main.rs`).

mod bad_input;
mod bode;
mod collect;
mod interrupt;
mod policy;
mod record;
mod relocate;
mod robustness;
mod study;
mod sweep;
mod tasks;
mod teleop;
mod util;
