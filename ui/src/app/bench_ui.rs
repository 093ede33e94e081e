//! `tapmo bench ui`: the UI thread's frame figures while generating and while a take plays with no job,
//! printed and logged, and the resident memory across its generations; the bench session generates at
//! full and at reduced viewport resolution (`--generations N`: N times, alternating), then closes the
//! window.

use eframe::egui;

use super::state::{FrameSample, TapmoApp};

/// "longest L ms, median M ms" of some frame figures.
fn spread(mut v: Vec<f32>) -> String {
    if v.is_empty() {
        return "n/a".into();
    }
    v.sort_by(f32::total_cmp);
    format!(
        "longest {:.1} ms, median {:.1} ms",
        v[v.len() - 1],
        v[v.len() / 2]
    )
}

/// The figures of a run of frames, one line.
fn frames_line(what: &str, frames: &[FrameSample], scale: f32, software_gpu: bool) -> String {
    format!(
        "UI frames {what}: interval {}; UI thread's work {}; {} frames (viewport at {:.0} % resolution{})",
        spread(frames.iter().map(|f| f.interval_ms).collect()),
        spread(frames.iter().filter_map(|f| f.work_ms).collect()),
        frames.len(),
        100.0 * scale,
        if software_gpu { ", software GPU" } else { "" }
    )
}

impl TapmoApp {
    /// The UI thread's frame figures of the generation that just finished (status line and log; printed
    /// by `tapmo bench ui`). The worker samples on its own thread, so these stay small.
    pub fn report_frames(&mut self) {
        let mut f = std::mem::take(&mut self.rt.generating_frames);
        if f.len() < 2 {
            return;
        }
        // The first interval spans the click that started the job.
        f.remove(0);
        let line = frames_line(
            "while generating",
            &f,
            self.viewport_scale(),
            self.session.software_gpu,
        );
        tracing::info!("{line}");
        if self.session.bench_ui {
            outln!("ui: {line}");
        }
    }

    /// `tapmo bench ui`: one generation with the viewport at full resolution, one at this adapter's
    /// reduced one (the same on a real GPU), more up to `--generations` alternating the two, then the
    /// resident memory after the first and the last, the idle baseline, and close.
    pub fn bench_ui_step(&mut self, ctx: &egui::Context) {
        let reduced = if self.session.software_gpu { 0.5 } else { 1.0 };
        if self.rt.rig.is_some() && !self.rt.generating {
            let done = self.rt.takes.len();
            if done > 0 && self.session.bench_memory.last().is_none_or(|m| m.0 != done) {
                self.session
                    .bench_memory
                    .push((done, crate::cli::bench::process_memory_bytes("VmRSS")));
            }
            if done < self.session.bench_generations {
                self.session.viewport_scale =
                    Some(if done.is_multiple_of(2) { 1.0 } else { reduced });
                self.generate();
            } else {
                // The baseline: the same window playing the last take with no job running.
                self.rt.playing = true;
                self.session.viewport_scale = Some(1.0);
                let idle = self.rt.idle_frames.get_or_insert_with(Vec::new);
                if idle.len() > 60 {
                    let line = frames_line(
                        "while playing, no job",
                        &idle[1..],
                        1.0,
                        self.session.software_gpu,
                    );
                    outln!("ui: {line}");
                    outln!(
                        "ui: {}",
                        memory_line(&self.session.bench_memory, &self.rt.takes)
                    );
                    self.session.bench_ui = false;
                    ctx.send_viewport_cmd(egui::ViewportCommand::Close);
                }
            }
        }
        ctx.request_repaint();
    }
}

/// Resident memory after the first and the last generation, beside what the takes themselves hold.
fn memory_line(memory: &[(usize, u64)], takes: &[std::sync::Arc<super::document::Take>]) -> String {
    let mb = |b: u64| b as f64 / (1 << 20) as f64;
    let (Some(first), Some(last)) = (memory.first(), memory.last()) else {
        return "resident memory: not measured".into();
    };
    let held: usize = takes.iter().map(|t| t.motion.data.len() * 4).sum();
    let per_take = held as f64 / takes.len().max(1) as f64;
    format!(
        "resident memory after generation {}: {:.0} MB, after generation {}: {:.0} MB ({:+.1} MB; the {} takes \
         hold {:.2} MB of motion, so {:+.1} MB is not the takes')",
        first.0,
        mb(first.1),
        last.0,
        mb(last.1),
        mb(last.1) - mb(first.1),
        takes.len(),
        mb(held as u64),
        mb(last.1) - mb(first.1) - mb((per_take * (last.0 - first.0) as f64) as u64),
    )
}
