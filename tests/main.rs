//! End-to-end tests of the `simbench` binary (one integration-test binary, by design).

mod bad_input;
mod bode;
mod collect;
mod policy;
mod record;
mod sweep;
mod tasks;
mod teleop;
mod util;
