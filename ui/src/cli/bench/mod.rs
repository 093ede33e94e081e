//! `tapmo bench`: medians of the engine's costly steps on synthetic inputs of fixed size.

use anyhow::Context;
use clap::ValueEnum;
use std::time::{Duration, Instant};

use tapmo::export::{ExportOptions, glb_bytes};
use tapmo::mesh::{Normalization, Topology, shapes};
use tapmo::motion::{HandleFrame, HandleMotion, HandleRig};

mod viewport;

#[derive(clap::Args)]
pub struct BenchArgs {
    #[arg(value_enum, default_value_t = Which::All)]
    pub which: Which,
    /// Repetitions per measurement.
    #[arg(long, default_value_t = 7)]
    pub repeats: usize,
    /// With `ui`: drive the app through heatmap, generation and a locked regeneration, saving
    /// screenshots in this folder.
    #[arg(long)]
    pub shots: Option<std::path::PathBuf>,
    /// With `ui`: generations in the one app session (a soak: the resident memory after the first and
    /// the last is printed). The first two are at full and at reduced viewport resolution.
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u32).range(2..=1000))]
    pub generations: u32,
    /// With `ui`: autosave as the app does, every this many seconds (0: after every edit), to the
    /// app's autosave file (`$XDG_DATA_HOME/tapmo/autosave.tapmo`). Without it a benchmark never
    /// autosaves, so it cannot replace the user's own autosave.
    #[arg(long, value_name = "SECONDS", value_parser = autosave_seconds)]
    pub autosave_every: Option<Duration>,
}

fn autosave_seconds(s: &str) -> Result<Duration, String> {
    let secs: f64 = s
        .parse()
        .map_err(|_| format!("'{s}' is not a number of seconds"))?;
    if !(0.0..=3600.0).contains(&secs) {
        return Err(format!("{secs} s: expected 0 to 3600 seconds"));
    }
    Ok(Duration::from_secs_f64(secs))
}

#[derive(Clone, Copy, ValueEnum)]
pub enum Which {
    All,
    /// Load + normalise + topology of a 200k-vertex OBJ.
    Io,
    /// Export of 120 frames × 30 handles.
    Export,
    /// Text encoder: weight load and one prompt.
    Text,
    /// Handle prediction at 5k, 20k and 200k vertices.
    Rig,
    /// The viewport's frame with a 100k-vertex skinned mesh on this machine's wgpu adapter.
    Viewport,
    /// The shipped diffusion model: a 6 s motion, DDIM 50 steps, the default guidance, and the first preview.
    Sample,
    /// A 1M-vertex OBJ: load, rig (prediction and weight transfer), export of 120 frames, the peak
    /// memory (not part of `all`: it writes 72 MB and takes half a minute).
    Scale,
    /// The app in a real window: one generation on the default character with the shipped model; the
    /// UI thread's longest frame meanwhile (not part of `all`: it needs a display).
    Ui,
}

fn median(mut v: Vec<Duration>) -> Duration {
    v.sort();
    v[v.len() / 2]
}

fn time(repeats: usize, mut f: impl FnMut()) -> Duration {
    median(
        (0..repeats.max(1))
            .map(|_| {
                let t = Instant::now();
                f();
                t.elapsed()
            })
            .collect(),
    )
}

pub fn run(a: BenchArgs) -> anyhow::Result<()> {
    let BenchArgs {
        which,
        repeats,
        shots,
        generations,
        autosave_every,
    } = a;
    if matches!(which, Which::All | Which::Io) {
        let mesh = shapes::capsule(448, 448);
        let dir = tempfile_dir()?;
        let path = dir.join("bench-200k.obj");
        std::fs::write(&path, shapes::to_obj(&mesh))?;
        let mut stats = (0, 0);
        let d = time(repeats, || {
            let m = tapmo::mesh::load_obj(&path).expect("bench mesh loads");
            let n = Normalization::from_points(&m.positions);
            let _p = n.apply(&m.positions);
            let t = Topology::build(&m);
            stats = (m.vertex_count(), t.edges.len());
        });
        let load = time(repeats, || {
            tapmo::mesh::load_obj(&path).expect("bench mesh loads");
        });
        let m = tapmo::mesh::load_obj(&path)?;
        let topo = time(repeats, || {
            Topology::build(&m);
        });
        outln!(
            "io: load + normalise + topology of {} vertices ({} edges): median {:.1} ms (load {:.1} ms, topology {:.1} ms), {repeats} runs",
            stats.0,
            stats.1,
            ms(d),
            ms(load),
            ms(topo)
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
    if matches!(which, Which::All | Which::Export) {
        let mesh = shapes::capsule(100, 100);
        let k = 30;
        // Smooth bands along the height, two or three handles per vertex.
        let rig = HandleRig::banded(&mesh.positions, k, 20.0);
        let motion = swaying_motion(k, 120, 0.05, 0.05);
        let mut size = 0;
        let d = time(repeats, || {
            size = glb_bytes(&mesh, &rig, &motion, &ExportOptions::default())
                .0
                .len();
        });
        outln!(
            "export: 120 frames × 30 handles, {} vertices: median {:.1} ms ({} bytes, including the top-4/top-8 error measurement), {repeats} runs",
            mesh.vertex_count(),
            ms(d),
            size
        );
    }
    if matches!(which, Which::All | Which::Text) {
        use tapmo::text::{MiniLm, TextEncoder};
        let device = burn::prelude::Device::flex();
        let load = time(repeats, || {
            MiniLm::load_default(&device).expect("text encoder loads");
        });
        let enc = MiniLm::load_default(&device)?;
        let prompts = [
            "a person walks slowly",
            "an old man waves with his left hand",
            "the horse gallops across the field",
        ];
        enc.encode(prompts[0])?;
        let mut i = 0;
        let one = time(repeats.max(20), || {
            enc.encode(prompts[i % prompts.len()]).expect("encodes");
            i += 1;
        });
        outln!(
            "text: weight load median {:.1} ms; one prompt encoded median {:.1} ms ({} threads)",
            ms(load),
            ms(one),
            std::thread::available_parallelism()
                .map(|n| n.get())
                .unwrap_or(1)
        );
    }
    if matches!(which, Which::Scale) {
        return scale(repeats.min(3));
    }
    if matches!(which, Which::Ui) {
        if let Some(dir) = &shots {
            std::fs::create_dir_all(dir)?;
        }
        return crate::app::run_with(Some(generations as usize), shots, autosave_every, None);
    }
    if matches!(which, Which::All | Which::Sample) {
        sample(repeats)?;
    }
    if matches!(which, Which::All | Which::Viewport) {
        viewport::run(repeats)?;
    }
    if matches!(which, Which::All | Which::Rig) {
        use tapmo::handles::{HandlePredictor, UpAxis};
        let device = burn::prelude::Device::flex();
        let p = match HandlePredictor::load_default(&device) {
            Ok(p) => p,
            Err(e) => {
                outln!(
                    "rig: shipped weights not loadable ({e}); timing an untrained network of the same size"
                );
                HandlePredictor::new(tapmo::handles::model::HandleNetConfig::new(), &device)
            }
        };
        for (rings, segs) in [(100, 50), (200, 100), (448, 448)] {
            let mesh = shapes::capsule(rings, segs);
            p.predict(&mesh, UpAxis::Y)?;
            let mut g = 0;
            let d = time(repeats, || {
                g = p
                    .predict(&mesh, UpAxis::Y)
                    .expect("predicts")
                    .graph_vertices;
            });
            outln!(
                "rig: {} vertices ({} in the graph): median {:.1} ms, {repeats} runs",
                mesh.vertex_count(),
                g,
                ms(d)
            );
        }
    }
    Ok(())
}

/// `bench scale`: the stages of `tapmo animate` that grow with the mesh, on a 1M-vertex capsule (the
/// sampling does not: it sees only the handles).
fn scale(repeats: usize) -> anyhow::Result<()> {
    use tapmo::handles::{HandlePredictor, UpAxis};
    let mesh = shapes::capsule(1000, 1000);
    let dir = tempfile_dir()?;
    let path = dir.join("bench-1m.obj");
    std::fs::write(&path, shapes::to_obj(&mesh))?;
    let bytes = std::fs::metadata(&path)?.len();
    drop(mesh);
    let device = burn::prelude::Device::flex();
    let p = HandlePredictor::load_default(&device)?;
    let load = time(repeats, || {
        tapmo::mesh::load(&path).expect("bench mesh loads");
    });
    let mesh = tapmo::mesh::load(&path)?.mesh;
    let mut rig = None;
    let predict = time(repeats, || {
        rig = Some(p.predict(&mesh, UpAxis::Y).expect("predicts").rig);
    });
    let rig = rig.context("no rig")?;
    let k = rig.handle_count();
    let motion = swaying_motion(k, 120, 0.05, 0.0);
    let mut size = 0;
    let export = time(repeats, || {
        size = glb_bytes(&mesh, &rig, &motion, &ExportOptions::default())
            .0
            .len();
    });
    let _ = std::fs::remove_dir_all(&dir);
    outln!(
        "scale: {} vertices ({} MB OBJ): load median {:.2} s, rig {:.2} s, export of 120 frames {:.2} s ({} MB GLB); peak memory {:.2} GB; {repeats} runs",
        mesh.vertex_count(),
        bytes / 1_000_000,
        load.as_secs_f64(),
        predict.as_secs_f64(),
        export.as_secs_f64(),
        size / 1_000_000,
        process_memory_bytes("VmHWM") as f64 / 1e9
    );
    Ok(())
}

/// One memory figure of this process from Linux's `/proc/self/status` (`"VmHWM"`: peak resident,
/// `"VmRSS"`: resident now), in bytes; 0 where unknown.
pub(crate) fn process_memory_bytes(field: &str) -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.strip_prefix(field).is_some_and(|r| r.starts_with(':')))
                .and_then(|l| l.split_whitespace().nth(1)?.parse::<u64>().ok())
        })
        .map_or(0, |kb| kb * 1024)
}

/// A synthetic take for timing: every handle sways about Z (phase `rate` per frame, shifted per handle),
/// the body travels `travel` per frame along Z.
pub(crate) fn swaying_motion(k: usize, frames: usize, rate: f32, travel: f32) -> HandleMotion {
    let mut motion = HandleMotion::new(k, 20.0);
    for f in 0..frames {
        let mut fr = HandleFrame::rest(k);
        for h in 0..k {
            fr.local_rotation[h] =
                glam::Mat3::from_rotation_z((f as f32 * rate + h as f32).sin() * 0.3);
        }
        fr.root_translation = glam::Vec3::Z * f as f32 * travel;
        motion.push_frame(&fr);
    }
    motion
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

fn tempfile_dir() -> anyhow::Result<std::path::PathBuf> {
    let d = std::env::temp_dir().join(format!("tapmo-bench-{}", std::process::id()));
    std::fs::create_dir_all(&d)?;
    Ok(d)
}

/// Sampling speed of the shipped model on the CPU: total time of a 6 s motion (120 frames, DDIM 50
/// steps, the default guidance: 50 batched forward passes of two) and the time until the first streamed x̂₀.
fn sample(repeats: usize) -> anyhow::Result<()> {
    use std::sync::atomic::AtomicBool;
    use tapmo::diffusion::sample::{Articulate, Condition, SampleOptions, sample};
    use tapmo::text::{MiniLm, TextEncoder};
    let device = burn::prelude::Device::flex();
    let model =
        tapmo::diffusion::MotionDiffusion::load(&tapmo::diffusion::default_weights(), &device)?;
    let text = MiniLm::load_default(&device)?.encode("a person walks forward and waves")?;
    // The bundled default character with its predicted rig, so the joint closing is timed too.
    let path = tapmo::assets::assets_dir().join("characters/Casual.glb");
    let mesh = tapmo::mesh::load(&path)?.mesh;
    let pred = tapmo::handles::HandlePredictor::load_default(&device)?
        .predict(&mesh, tapmo::handles::UpAxis::Y)?;
    let nrig = tapmo::diffusion::animate::NormalizedRig::new(&pred.rig, &mesh.positions);
    let joints = tapmo::motion::Articulation::new(&nrig.norm.apply(&mesh.positions), &nrig.rig);
    let cond = Condition {
        text: &text,
        shape: &pred.shape_feature,
        articulation: Some(&joints),
    };
    let cancel = AtomicBool::new(false);
    let rest = nrig.norm.apply(&mesh.positions);
    for articulate in [Articulate::EveryStep, Articulate::Final, Articulate::Off] {
        let options = SampleOptions {
            frames: 120,
            steps: 50,
            guidance: tapmo::project::DEFAULT_GUIDANCE,
            articulate,
            ..Default::default()
        };
        let mut firsts = Vec::new();
        let totals = time(repeats, || {
            let t = Instant::now();
            let mut first = None;
            sample(&model, &cond, None, &options, &cancel, |_| {
                first.get_or_insert_with(|| t.elapsed());
            })
            .expect("samples");
            firsts.push(first.unwrap_or_default());
        });
        outln!(
            "sample: 6 s motion (120 frames) on Casual, DDIM 50 steps, guidance {}, d {} × {} layers, joints closed {articulate:?}: median {:.0} ms in total, first streamed preview after median {:.0} ms, {repeats} runs",
            tapmo::project::DEFAULT_GUIDANCE,
            model.meta.config.d_model,
            model.meta.config.layers,
            ms(totals),
            ms(median(firsts))
        );
    }
    // The last pass `generate_on_mesh` makes, on every streamed preview and on the result.
    let motion = sample(&model, &cond, None, &Default::default(), &cancel, |_| {})?;
    let feet = tapmo::motion::feet::Feet::new(&rest, &nrig.rig)
        .ok_or_else(|| anyhow::anyhow!("the Casual has no feet on the ground"))?;
    let planting = time(repeats, || {
        std::hint::black_box(feet.plant(&rest, &nrig.rig, &motion, &Default::default()));
    });
    outln!(
        "sample: planting the feet of a {:.0} s motion on Casual ({} feet): median {:.1} ms, {repeats} runs",
        motion.duration(),
        feet.count(),
        ms(planting)
    );
    // With the steps before it (the default): the legs' IK on every frame.
    match tapmo::motion::steps::Legs::find(&rest, &nrig.rig, &feet) {
        Ok(legs) => {
            let stepping = time(repeats, || {
                std::hint::black_box(tapmo::motion::steps::footwork(
                    &feet,
                    Some(&legs),
                    &rest,
                    &nrig.rig,
                    &motion,
                    &[],
                ));
            });
            outln!(
                "sample: steps, then planting, on the same motion ({} legs): median {:.1} ms, {repeats} runs",
                legs.count(),
                ms(stepping)
            );
        }
        Err(why) => outln!("sample: steps: the Casual's bench rig has no legs to step ({why})"),
    }
    Ok(())
}
