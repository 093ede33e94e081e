//! What the training subcommands share: the progress-bar style, the bar and `--minutes` deadline of a
//! training run, and the history table written beside the weights.

use tapmo::train_loop::Progress;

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

/// Runs `train` to the moment a run given `--minutes` stops (with a checkpoint), with a bar of `steps`
/// steps showing `message` of each progress report (when it gives one).
pub fn train<L, P, R>(
    steps: usize,
    minutes: Option<f64>,
    train: impl FnOnce(
        Option<std::time::Instant>,
        &mut dyn FnMut(Progress<'_, L, P>),
    ) -> tapmo::Result<R>,
    message: impl Fn(&Progress<'_, L, P>) -> Option<String>,
) -> anyhow::Result<R> {
    let deadline =
        minutes.map(|m| std::time::Instant::now() + std::time::Duration::from_secs_f64(m * 60.0));
    let bar = bar(steps as u64, "");
    let result = train(deadline, &mut |p| {
        bar.set_position(p.step as u64);
        if let Some(m) = message(&p) {
            bar.set_message(m);
        }
    })?;
    bar.finish();
    Ok(result)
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
