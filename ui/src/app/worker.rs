//! The app's worker: one thread with a job queue for loading, rigging, generating and exporting, so the UI
//! thread never waits. Every job reports progress and its result as events, then asks for a repaint;
//! generation streams x̂₀ at every step and can be cancelled.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc::{Receiver, Sender, channel};

use burn::prelude::Device;
use tapmo::diffusion::MotionDiffusion;
use tapmo::diffusion::animate::{
    Keep, NormalizedRig, OnMesh, Segment, generate_on_mesh, to_mesh_units,
};
use tapmo::diffusion::sample::SampleOptions;
use tapmo::handles::{HandlePredictor, Prediction, UpAxis};
use tapmo::mesh::{Character, Mesh};
use tapmo::motion::{HandleMotion, HandleRig};
use tapmo::text::MiniLm;

/// Where the worker finds its networks (the shipped assets unless a test or setting says otherwise).
#[derive(Clone, Debug, Default)]
pub struct ModelPaths {
    pub diffusion: Option<PathBuf>,
    pub handles: Option<PathBuf>,
}

pub struct GenerateJob {
    pub mesh: Arc<Mesh>,
    pub rig: Arc<HandleRig>,
    pub shape_feature: Arc<Vec<f32>>,
    pub segments: Vec<Segment>,
    pub options: SampleOptions,
    /// Regenerate all but these parts of a base motion (in the mesh's units).
    pub lock: Option<(HandleMotion, Keep)>,
    /// Optimise the finished motion's distortion away on this mesh (unlocked handles only).
    pub refine: bool,
    /// Keep planted feet from sliding (`motion::feet`).
    pub plant_feet: bool,
    /// Make the feet step where the body travels (`motion::steps`), before planting them.
    pub step_feet: bool,
}

pub enum Job {
    Load(PathBuf),
    /// Rig the mesh, making the skin as asked.
    /// The mesh, its own skeleton and skin if it has them, and how to make the skin.
    Predict(
        Arc<Mesh>,
        Option<Arc<tapmo::rig::SkeletalRig>>,
        tapmo::handles::SkinOptions,
    ),
    Generate(Box<GenerateJob>),
    /// Takes (name, motion) into one GLB, one animation each: on the handle bones, or fitted onto the
    /// character's own skeleton (`onto`).
    Export {
        path: PathBuf,
        mesh: Arc<Mesh>,
        rig: Arc<HandleRig>,
        takes: Vec<(String, HandleMotion)>,
        onto: Option<Arc<tapmo::rig::SkeletalRig>>,
        /// Also write the first take as BVH beside the GLB (`<name>.bvh`), on the same bones.
        bvh: bool,
    },
}

impl Job {
    /// The event that reports this job as failed with `message` (what a panic in it becomes).
    pub fn failed(&self, message: String) -> Event {
        match self {
            Job::Load(path) => Event::Loaded(path.clone(), Err(message)),
            Job::Predict(..) => Event::Predicted(Err(message)),
            Job::Generate(_) => Event::Generated(Err(message)),
            Job::Export { .. } => Event::Exported(Err(message)),
        }
    }
}

pub enum Event {
    Loaded(PathBuf, Result<Box<Character>, String>),
    Predicted(Result<Box<Prediction>, String>),
    /// `(step, steps)` of the running generation and its x̂₀ in the mesh's units.
    Preview(usize, usize, HandleMotion),
    Generated(Result<HandleMotion, String>),
    /// The file written and what it holds.
    Exported(Result<(PathBuf, String), String>),
}

pub struct Worker {
    jobs: Sender<Job>,
    events: Receiver<Event>,
    pub cancel: Arc<AtomicBool>,
    pending: Arc<AtomicUsize>,
}

struct Models {
    paths: ModelPaths,
    device: Device,
    predictor: Option<HandlePredictor>,
    encoder: Option<MiniLm>,
    diffusion: Option<MotionDiffusion>,
}

impl Models {
    fn predictor(&mut self) -> Result<&mut HandlePredictor, String> {
        if self.predictor.is_none() {
            let p = match &self.paths.handles {
                Some(p) => HandlePredictor::load(p, &self.device),
                None => HandlePredictor::load_default(&self.device),
            }
            .map_err(|e| e.to_string())?;
            self.predictor = Some(p);
        }
        self.predictor
            .as_mut()
            .ok_or_else(|| "no handle predictor".into())
    }

    fn text_and_diffusion(&mut self) -> Result<(&MiniLm, &MotionDiffusion), String> {
        if self.encoder.is_none() {
            self.encoder = Some(MiniLm::load_default(&self.device).map_err(|e| e.to_string())?);
        }
        if self.diffusion.is_none() {
            let path = self
                .paths
                .diffusion
                .clone()
                .unwrap_or_else(tapmo::diffusion::default_weights);
            self.diffusion =
                Some(MotionDiffusion::load(&path, &self.device).map_err(|e| e.to_string())?);
        }
        match (&self.encoder, &self.diffusion) {
            (Some(e), Some(d)) => Ok((e, d)),
            _ => Err("models not loaded".into()),
        }
    }
}

impl Worker {
    /// Starts the worker; its networks run on `backend` (the CPU if that device cannot be made).
    pub fn spawn(
        paths: ModelPaths,
        backend: tapmo::compute::Backend,
        repaint: impl Fn() + Send + 'static,
    ) -> Self {
        let (jobs, job_rx) = channel::<Job>();
        let (event_tx, events) = channel::<Event>();
        let cancel = Arc::new(AtomicBool::new(false));
        let pending = Arc::new(AtomicUsize::new(0));
        let (c, p) = (cancel.clone(), pending.clone());
        std::thread::Builder::new()
            .name("tapmo-worker".into())
            .spawn(move || {
                let mut models = Models {
                    paths,
                    device: tapmo::compute::device(backend).unwrap_or_else(|_| Device::flex()),
                    predictor: None,
                    encoder: None,
                    diffusion: None,
                };
                for job in job_rx {
                    let send = |e: Event| {
                        let _ = event_tx.send(e);
                        repaint();
                    };
                    // A panic in a job must not take the app down: report it as that job's error.
                    let failed = job.failed("failed unexpectedly (see the log)".into());
                    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                        run(&mut models, job, &c, &send)
                    }));
                    if result.is_err() {
                        send(failed);
                    }
                    p.fetch_sub(1, Ordering::SeqCst);
                    repaint();
                }
            })
            .ok();
        Self {
            jobs,
            events,
            cancel,
            pending,
        }
    }

    pub fn submit(&self, job: Job) {
        if matches!(job, Job::Generate(_)) {
            self.cancel.store(false, Ordering::SeqCst);
        }
        self.pending.fetch_add(1, Ordering::SeqCst);
        if self.jobs.send(job).is_err() {
            self.pending.fetch_sub(1, Ordering::SeqCst);
        }
    }

    pub fn busy(&self) -> bool {
        self.pending.load(Ordering::SeqCst) > 0
    }

    pub fn poll(&self) -> Vec<Event> {
        self.events.try_iter().collect()
    }
}

fn run(models: &mut Models, job: Job, cancel: &AtomicBool, send: &dyn Fn(Event)) {
    match job {
        Job::Load(path) => {
            let r = tapmo::mesh::load(&path)
                .map(Box::new)
                .map_err(|e| e.to_string());
            send(Event::Loaded(path, r));
        }
        Job::Predict(mesh, own, skin) => {
            let r = models.predictor().and_then(|p| {
                p.set_skin(skin).map_err(|e| e.to_string())?;
                p.predict_character(&mesh, own.as_deref(), UpAxis::Y)
                    .map(Box::new)
                    .map_err(|e| e.to_string())
            });
            send(Event::Predicted(r));
        }
        Job::Generate(g) => {
            let r = generate_job(models, &g, cancel, send);
            send(Event::Generated(r));
        }
        Job::Export {
            path,
            mesh,
            rig,
            takes,
            onto,
            bvh,
        } => {
            let r = export_job(&path, &mesh, &rig, &takes, onto.as_deref(), bvh)
                .map(|note| (path, note))
                .map_err(|e| e.to_string());
            send(Event::Exported(r));
        }
    }
}

fn export_job(
    path: &std::path::Path,
    mesh: &Mesh,
    rig: &HandleRig,
    takes: &[(String, HandleMotion)],
    onto: Option<&tapmo::rig::SkeletalRig>,
    bvh: bool,
) -> tapmo::error::Result<String> {
    let n = takes.len();
    let what = if n == 1 {
        "1 take".to_string()
    } else {
        format!("{n} takes")
    };
    let named: Vec<_> = takes
        .iter()
        .map(|(name, motion)| tapmo::export::NamedMotion { name, motion })
        .collect();
    let bvh_path = path.with_extension("bvh");
    let r = tapmo::export::export_takes(path, mesh, rig, &named, onto, bvh.then_some(&*bvh_path))?;
    let mut note = match (onto, r.fit) {
        (Some(skeletal), Some(fit)) => format!(
            "{what} on its own skeleton ({} joints; mean fit error {:.2} % of height)",
            skeletal.skeleton.len(),
            fit.mean * 100.0
        ),
        _ => format!("{what} on {} handle bones", rig.handle_count()),
    };
    if r.bvh_joints.is_some() {
        note += &format!(", the first as {}", bvh_path.display());
    }
    Ok(note)
}

fn generate_job(
    models: &mut Models,
    g: &GenerateJob,
    cancel: &AtomicBool,
    send: &dyn Fn(Event),
) -> Result<HandleMotion, String> {
    let (encoder, model) = models.text_and_diffusion()?;
    let nrig = NormalizedRig::new(&g.rig, &g.mesh.positions);
    let job = OnMesh {
        shape_feature: &g.shape_feature,
        nrig: &nrig,
        positions: &g.mesh.positions,
        triangles: &g.mesh.triangles,
        keep: g.lock.as_ref().map(|(base, keep)| (base, keep)),
        refine: g.refine,
        plant_feet: g.plant_feet,
        step_feet: g.step_feet,
    };
    generate_on_mesh(
        model,
        encoder,
        &job,
        &g.segments,
        &g.options,
        cancel,
        |_, p| {
            send(Event::Preview(
                p.step,
                p.steps,
                to_mesh_units(p.x0, &nrig.norm),
            ))
        },
    )
    .map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_failed_job_is_reported_as_that_job() {
        let mesh = Arc::new(tapmo::mesh::shapes::capsule(4, 4));
        let rig = Arc::new(HandleRig::banded(&mesh.positions, 2, 4.0));
        let load = Job::Load("a.glb".into()).failed("boom".into());
        assert!(matches!(load, Event::Loaded(p, Err(e)) if p.ends_with("a.glb") && e == "boom"));
        let predict = Job::Predict(mesh.clone(), None, Default::default()).failed("boom".into());
        assert!(matches!(predict, Event::Predicted(Err(_))));
        let export = Job::Export {
            path: "t.glb".into(),
            mesh,
            rig,
            takes: Vec::new(),
            onto: None,
            bvh: false,
        }
        .failed("boom".into());
        assert!(matches!(export, Event::Exported(Err(_))));
    }
}
