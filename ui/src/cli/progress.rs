//! What the training subcommands share: the progress-bar style, the `--minutes` deadline, and the
//! history table written beside the weights.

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

/// The moment a run given `--minutes` stops (with a checkpoint).
pub fn deadline(minutes: Option<f64>) -> Option<std::time::Instant> {
    minutes.map(|m| std::time::Instant::now() + std::time::Duration::from_secs_f64(m * 60.0))
}

/// Prints a run's history table and writes it (atomically) to `<out>.history.md`.
pub fn publish_history(out: &std::path::Path, md: &str) -> anyhow::Result<()> {
    outln!("{md}");
    let path = out.with_extension("history.md");
    tapmo::error::write_atomic(&path, md.as_bytes())?;
    eprintln!(
        "weights in {}, history in {}",
        out.display(),
        path.display()
    );
    Ok(())
}
