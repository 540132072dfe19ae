//! The Geomagic Touch backend: a `control::Rig` over two devices through the
//! OpenHaptics HD API, loaded at run time so the workspace builds and tests with no SDK.
//!
//! Not implemented yet — see `hardware/README.md` for the design this crate will follow.
//! Nothing here pretends to drive a device.
