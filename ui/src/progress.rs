//! The one progress-bar style of the long-running subcommands.

/// A bar of `len` steps: `{bar} pos/len [elapsed < eta] message`; `unit` follows the count (may be empty).
pub fn bar(len: u64, unit: &str) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(len);
    let template = format!("{{bar:30}} {{pos}}/{{len}}{unit} [{{elapsed}} < {{eta}}] {{msg}}");
    bar.set_style(
        indicatif::ProgressStyle::with_template(&template)
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar
}
