//! Generation and the worker's events: the job a click on Generate sends (prompt settings, lock), and what
//! comes back on the worker's one channel — the loaded character, its rig, streamed previews, the finished
//! take, an export's report.

use std::sync::Arc;

use super::document::Take;
use super::state::{Runtime, TapmoApp};
use super::worker::{Event, GenerateJob, Job};
use tapmo::diffusion::sample::{SampleOptions, Sampler};

impl TapmoApp {
    pub fn generate(&mut self) {
        let (Some(mesh), Some(rig), Some(shape)) =
            (&self.rt.mesh, &self.rt.rig, &self.rt.shape_feature)
        else {
            self.rt.error = Some("Predict the rig first (Rig ▸ Predict handles).".into());
            return;
        };
        let lock = match (self.lock.clone(), self.rt.current) {
            (Some(k), Some(_)) if k.handles(rig).is_empty() => {
                self.rt.error = Some(
                    "Nothing is kept: pick handles (Ctrl+click in the viewport) or choose a preset.".into(),
                );
                return;
            }
            (Some(k), Some(i)) => Some((self.rt.takes[i].motion.clone(), k)),
            (Some(_), None) => {
                self.rt.error =
                    Some("Locking needs a take to keep parts of: generate one first.".into());
                return;
            }
            _ => None,
        };
        let segments = match tapmo::diffusion::animate::parse_chain(
            &self.settings.prompt,
            self.settings.seconds,
        ) {
            Ok(s) => s,
            Err(e) => {
                self.rt.error = Some(e.to_string());
                return;
            }
        };
        let job = GenerateJob {
            mesh: mesh.clone(),
            rig: rig.clone(),
            shape_feature: shape.clone(),
            segments,
            options: SampleOptions {
                frames: 1,
                steps: self.settings.steps,
                guidance: self.settings.guidance,
                seed: self.settings.seed,
                sampler: Sampler::Ddim,
                smoothing: self.settings.smoothing,
                adaptation: false,
                joints: tapmo::motion::articulate::JointOptions {
                    limit: self.settings.joint_limit(),
                    ..Default::default()
                },
                ..Default::default()
            },
            lock,
            refine: self.settings.fix_distortion,
            plant_feet: self.settings.plant_feet,
            step_feet: self.settings.step_feet,
        };
        self.rt.generating = true;
        self.rt.generating_fix = self.settings.fix_distortion;
        self.rt.error = None;
        self.rt.status = "generating…".into();
        if let Some(w) = self.worker() {
            w.submit(Job::Generate(Box::new(job)));
        }
    }

    /// Applies the worker's events.
    pub fn poll(&mut self) {
        let events = self.worker().map(|w| w.poll()).unwrap_or_default();
        for e in events {
            self.apply(e);
        }
    }

    /// Applies one event of the worker.
    pub fn apply(&mut self, e: Event) {
        {
            match e {
                Event::Loaded(path, Ok(c)) => {
                    let c = *c;
                    self.rt.status =
                        format!("{}: {} vertices", path.display(), c.mesh.vertex_count());
                    if let Some(b) = c.mesh.bounds() {
                        self.camera.frame(b.min, b.max);
                    }
                    let mesh = Arc::new(c.mesh);
                    let pending = self.rt.pending_project.take();
                    // A new document: everything of the last character goes, the counters that key
                    // caches keep counting, and the session (worker, dialogs, …) is not touched.
                    self.rt = Runtime {
                        mesh_path: Some(path.clone()),
                        mesh: Some(mesh.clone()),
                        skeleton: c.rig.map(Arc::new),
                        version: self.rt.version + 1,
                        status: std::mem::take(&mut self.rt.status),
                        project_path: self.rt.project_path.take(),
                        takes_revision: self.rt.takes_revision + 1,
                        edits: self.rt.edits,
                        ..Default::default()
                    };
                    self.recent.retain(|p| p != &path);
                    self.recent.insert(0, path);
                    self.recent.truncate(10);
                    let rigged = match pending {
                        Some(p) => self.apply_project(p),
                        None => {
                            self.rt.project_path = None;
                            false
                        }
                    };
                    self.rt.history.reset(self.snapshot());
                    // Rig right away: everything else needs the handles.
                    if !rigged && let Some(w) = self.worker() {
                        w.submit(Job::Predict(mesh, self.rt.skeleton.clone(), self.skin));
                    }
                }
                Event::Loaded(path, Err(e)) => {
                    self.rt.pending_project = None;
                    self.rt.error = Some(format!("Could not open {}: {e}", path.display()));
                }
                Event::Predicted(Ok(p)) => {
                    self.rt.status = format!("{} handles predicted", p.rig.handle_count());
                    if p.limbs.from_joints > 0 {
                        self.rt.status += "; arms and legs laid along the limbs its skeleton names";
                    } else if p.limbs.four_legs {
                        self.rt.status += "; its four legs laid along its surface";
                    } else if !p.limbs.limbs.is_empty() {
                        self.rt.status +=
                            "; arms and legs laid along the limbs found on its surface";
                    } else if let Some(why) = &p.limbs.not_laid {
                        self.rt.status += &format!("; limbs not laid: {why}");
                    }
                    if p.limbs.mirrored >= tapmo::handles::mirror::SYMMETRIC {
                        self.rt.status += "; left and right rigged alike";
                    }
                    if let Some(own) = p.own_skin.filter(|o| o.used) {
                        self.rt.status += &format!(
                            "; its own skin: {} joints onto {} handles",
                            own.joints, own.handles
                        );
                    }
                    if p.pieces.rigid > 0 {
                        self.rt.status += &format!(
                            "; {} of {} separate pieces bound to one handle",
                            p.pieces.rigid, p.pieces.pieces
                        );
                    }
                    if let Some(mesh) = &self.rt.mesh {
                        self.rt.status += &legs_note(&mesh.positions, &p.rig);
                    }
                    self.rt.rig = Some(Arc::new(p.rig));
                    self.rt.shape_feature = Some(Arc::new(p.shape_feature));
                    self.rt.version += 1;
                }
                Event::Predicted(Err(e)) => self.rt.error = Some(format!("Rigging failed: {e}")),
                // The GPU skins the cached rest mesh with the preview's handles: nothing to rebuild.
                Event::Preview(step, steps, m) => {
                    self.rt.preview = Some((step, steps, m));
                    self.rt.previews_seen += 1;
                }
                Event::Generated(Ok(m)) => {
                    self.rt.generating = false;
                    self.report_frames();
                    self.rt.preview = None;
                    let n = self.rt.takes.len() + 1;
                    self.rt.takes.push(Arc::new(Take {
                        name: format!("take {n}"),
                        settings: self.settings.clone(),
                        motion: m,
                        locked: self.lock.clone(),
                    }));
                    self.rt.current = Some(self.rt.takes.len() - 1);
                    self.rt.takes_revision += 1;
                    self.rt.time = 0.0;
                    self.rt.playing = true;
                    self.rt.status = format!("take {n} ready");
                    self.rt.version += 1;
                }
                Event::Generated(Err(e)) => {
                    self.rt.generating = false;
                    self.rt.generating_frames.clear();
                    self.rt.preview = None;
                    self.rt.error = Some(format!("Generation stopped: {e}"));
                }
                Event::Exported(Ok((p, note))) => {
                    self.rt.status = format!("exported {}: {note}", p.display())
                }
                Event::Exported(Err(e)) => self.rt.error = Some(format!("Export failed: {e}")),
            }
        }
    }
}

/// What the status says of the legs the steps move (`motion::steps`): how many, or why none.
fn legs_note(rest: &[glam::Vec3], rig: &tapmo::motion::HandleRig) -> String {
    match tapmo::motion::steps::Legs::of_rig(rest, rig) {
        Ok(legs) => format!("; {} legs step where it travels", legs.count()),
        Err(why) => format!("; no legs to step: {why}"),
    }
}
