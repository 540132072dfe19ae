//! Progress bars of the long commands (collect, train, sweep), on stderr and only when it
//! is a terminal, so logs and pipes stay clean.

/// A bar of `len` steps with an indicatif `template`, hidden unless `visible`.
pub fn bar(len: u64, template: &str, visible: bool) -> indicatif::ProgressBar {
    let bar = if visible {
        indicatif::ProgressBar::new(len)
    } else {
        indicatif::ProgressBar::hidden()
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template(template)
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar
}
