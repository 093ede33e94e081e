//! `tapmo data build`: skeletal clips (Bandai takes on the template bodies, Quaternius characters with their
//! own clips) → handle motions with the frozen Handle Predictor, written as a [`cache`](super::cache).
//!
//! For every clip and body: the predictor runs once on the body's rest mesh; the clip is cut into windows of
//! 40–196 frames, each window faces +Z and starts above the origin, the mesh is posed by the skeleton
//! (linear blend skinning) and every frame is fitted (`motion::Fitter`) to a `HandleMotion`.

use glam::Vec3;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};

use super::bandai::{Take, archives, read_archive};
use super::body::{BodyShape, Proportions, proportioned_body, retargeted_clip, template_body};
use super::cache::{BodyEntry, BodyRig, BuildInfo, CacheWriter, INDEX_VERSION, Index, Item, Split};
use super::captions::{
    Reach, bandai_captions, character_kind, mirrored_caption, quaternius_caption,
};
use super::clips::windows;
use super::retarget::HumanoidRetarget;
use crate::error::{Error, Result};
use crate::handles::{HandlePredictor, UpAxis};
use crate::mesh::{Character, Mesh, Normalization, Topology};
use crate::motion::canonical::{canonical_frame, handle_masses};
use crate::motion::{FitOptions, Fitter, HandleMotion, HandleRig, blend, mean_vertex_distance};
use crate::rig::{Clip, FPS, SkeletalRig, linear_blend_skinning};

pub const MIN_FRAMES: usize = 40;
pub const MAX_FRAMES: usize = 196;
/// Windows of long clips start every this many frames (half a window: consecutive windows overlap).
pub const STRIDE: usize = 98;
/// Captions kept per Bandai take.
pub const CAPTIONS_PER_TAKE: usize = 6;
/// `FitOptions::joint_weight` of `tapmo data build`: off. Measured on 35 takes (`docs/EVAL.md`, session 9):
/// a joint weight of 10 closes the fitted joints (gap 40 → 2 % of height) but at 4 × the fit error
/// (0.9 → 4.1 % of height), and once the sampler's own closing is applied the free fit tears less (2.9 %
/// against 3.8 %) with a smaller error.
pub const JOINT_WEIGHT: f32 = 0.0;
/// `BuildOptions::varied_bodies` of `tapmo data build`.
pub const VARIED_BODIES: usize = 64;
/// `BuildOptions::procedural_humanoids` of `tapmo data build`: none in the shipped motion data (a
/// denoiser fine-tuned on a cache with 128 tore and fell more: `docs/EVAL.md`, session 39).
pub const PROCEDURAL_HUMANOIDS: usize = 0;
/// Vertices a procedural humanoid of the motion data aims at (the template bodies have ≈ 5k).
const PROCEDURAL_VERTICES: usize = 4000;

#[derive(Clone, Debug)]
pub struct BuildOptions {
    pub data: PathBuf,
    pub out: PathBuf,
    /// Keep only every n-th Bandai take (1 = all): for quick builds and tests.
    pub take_every: usize,
    pub quaternius: bool,
    /// Seeded template bodies of varied proportions (`Proportions::seeded(1..=n)`) beside the slim and
    /// heavy ones: each training take plays once on the slim or heavy body and once, mirrored with its
    /// captions' sides swapped, on one of these. Validation and test takes stay on slim and heavy only.
    pub varied_bodies: usize,
    /// Procedural humanoids (`crate::characters`, training seeds `0..n`: clothes, props, segmented
    /// bodies, chibi heads, T- and relaxed rest poses) that share the varied bodies' plays, each take
    /// retargeted onto the humanoid's own skeleton ([`HumanoidRetarget`]).
    pub procedural_humanoids: usize,
    pub threads: usize,
    pub fit: FitOptions,
    /// Recorded in the index.
    pub command: String,
    pub handle_weights: String,
}

/// A progress event.
#[derive(Clone, Debug)]
pub enum Progress {
    Stage(String),
    Clips { done: usize, total: usize },
}

/// What a build produced, for the report.
#[derive(Clone, Debug)]
pub struct BuildReport {
    pub index: Index,
    pub seconds: f64,
    pub unlabelled: Vec<String>,
    pub skipped: Vec<String>,
    /// Bandai takes of 1–2 s that hold their last pose to reach [`MIN_FRAMES`].
    pub padded: usize,
}

/// A body ready for fitting: the rest mesh (normalised), its rig and how to pose it.
struct Body {
    entry: BodyEntry,
    rest_n: Vec<Vec3>,
    norm: Normalization,
    rig: HandleRig,
    skeleton: SkeletalRig,
    /// Rest positions in the mesh's own space, for skinning.
    rest: Vec<Vec3>,
    inverse_bind: Vec<glam::Mat4>,
    triangles: Vec<[u32; 3]>,
    /// Per vertex, its mirror image's vertex (symmetric template and procedural bodies only).
    mirror: Option<MirrorMap>,
    /// How a Bandai take reaches a procedural humanoid's own skeleton (`None`: a template body, which
    /// is built on the Bandai skeleton).
    retarget: Option<HumanoidRetarget>,
}

/// A left–right symmetric body's vertex correspondence across its plane `x = plane` (normalised space).
struct MirrorMap {
    partner: Vec<u32>,
    plane: f32,
}

/// The mirror map of a body facing +Z, or `None` when the body is not symmetric enough for it (mean
/// distance from a reflected vertex to its partner above 1 % of the height).
///
/// Mirroring the posed surface, rather than the take's joint rotations, needs no knowledge of the
/// skeleton's joint frames (the Bandai joints' local axes differ from joint to joint and from side to side).
fn mirror_map(rest_n: &[Vec3]) -> Option<MirrorMap> {
    let n = rest_n.len().max(1) as f32;
    let plane = rest_n.iter().map(|p| p.x).sum::<f32>() / n;
    let reflect = |p: Vec3| Vec3::new(2.0 * plane - p.x, p.y, p.z);
    let (mut partner, mut err) = (Vec::with_capacity(rest_n.len()), 0.0f32);
    for &p in rest_n {
        let q = reflect(p);
        let (best, d) = rest_n
            .iter()
            .enumerate()
            .map(|(i, r)| (i, r.distance_squared(q)))
            .min_by(|a, b| a.1.total_cmp(&b.1))?;
        partner.push(best as u32);
        err += d.sqrt();
    }
    // Normalised bodies are 1 high.
    (err / n < 0.01).then_some(MirrorMap { partner, plane })
}

/// One clip to fit on one body.
struct Job<'a> {
    take: String,
    source: &'static str,
    body: usize,
    captions: Vec<String>,
    clip: &'a Clip,
    /// Bandai takes keep the body's bone lengths; Quaternius characters play their own clips.
    retarget: bool,
    /// Fitted to the mirror image of the posed body (see [`mirror_map`]).
    mirror: bool,
}

/// A Quaternius character as its cache body was made from it: its welded rest mesh (the cache body's
/// vertices, in the file's units) and its skeleton with the skin per welded vertex.
pub fn quaternius_body_mesh(data: &Path, id: &str) -> Result<(Mesh, SkeletalRig)> {
    let c = crate::mesh::load(&data.join("quaternius").join(id))?;
    let rig = c
        .rig
        .as_ref()
        .ok_or_else(|| Error::invalid(id, "no skeleton"))?;
    Ok(welded(&c.mesh, rig))
}

fn welded(mesh: &Mesh, rig: &SkeletalRig) -> (Mesh, SkeletalRig) {
    let topo = Topology::build(mesh);
    let mut first = vec![usize::MAX; topo.vertex_count()];
    for (v, &w) in topo.welded_from_vertex.iter().enumerate() {
        if first[w as usize] == usize::MAX {
            first[w as usize] = v;
        }
    }
    let mut skin = crate::rig::SkinWeights::new();
    for &v in &first {
        skin.push(rig.skin.influences(v).collect::<Vec<_>>(), 0);
    }
    let mesh = Mesh {
        positions: topo.positions.clone(),
        normals: topo.normals.clone(),
        triangles: topo.triangles.clone(),
        ..Default::default()
    };
    (
        mesh,
        SkeletalRig {
            skin,
            ..rig.clone()
        },
    )
}

fn make_body(
    predictor: &HandlePredictor,
    id: &str,
    source: &str,
    kind: &str,
    character: &Character,
) -> Result<Body> {
    let rig = character
        .rig
        .as_ref()
        .ok_or_else(|| Error::invalid(id, "no skeleton"))?;
    let (mesh, skeleton) = welded(&character.mesh, rig);
    let p = predictor.predict(&mesh, UpAxis::Y)?;
    let norm = Normalization::from_points(&mesh.positions);
    let rest_n = norm.apply(&mesh.positions);
    // The cache holds one weight set per body: the blend, which the motion data has always been fitted
    // through (pieces bound to one handle are a skinning choice, made again when a take is played).
    let hrig = HandleRig {
        handles: norm.apply(&p.rig.handles),
        weights: p.rig.blend.unwrap_or(p.rig.weights),
        blend: None,
        names: p.rig.names,
        chains: Vec::new(),
        skeleton_joints: Vec::new(),
        rest_turns: Vec::new(),
        twins: Vec::new(),
    };
    Ok(Body {
        entry: BodyEntry {
            id: id.to_string(),
            source: source.to_string(),
            kind: kind.to_string(),
            vertices: mesh.positions.len(),
            height_m: mesh.height(),
            shape_feature: p.shape_feature,
            file: String::new(),
        },
        norm,
        rig: hrig,
        inverse_bind: skeleton.skeleton.inverse_bind(),
        skeleton,
        rest: mesh.positions,
        triangles: mesh.triangles,
        mirror: (source == "template" || source == "procedural")
            .then(|| mirror_map(&rest_n))
            .flatten(),
        rest_n,
        retarget: None,
    })
}

/// Fits one window (or its mirror image): `(motion, mean fit error in % of height)`.
fn fit_window(body: &Body, clip: &Clip, fit: FitOptions, mirror: bool) -> (HandleMotion, f32) {
    let mirror = if mirror { body.mirror.as_ref() } else { None };
    let fitter = Fitter::new(&body.rest_n, &body.rig, fit);
    let masses = handle_masses(&body.rig);
    let mut motion = HandleMotion::new(body.rig.handle_count(), clip.fps);
    let mut prev = None;
    let (mut err, mut n) = (0.0f64, 0usize);
    for pose in &clip.frames {
        let m = body
            .skeleton
            .skeleton
            .skinning_matrices(pose, &body.inverse_bind);
        let posed = body
            .norm
            .apply(&linear_blend_skinning(&body.rest, &body.skeleton.skin, &m));
        let posed = match mirror {
            Some(mm) => mm
                .partner
                .iter()
                .map(|&p| {
                    let q = posed[p as usize];
                    Vec3::new(2.0 * mm.plane - q.x, q.y, q.z)
                })
                .collect(),
            None => posed,
        };
        let w = fitter.fit_world(&posed, prev.as_deref());
        let driven = blend(&body.rest_n, &body.rig, &w);
        err += mean_vertex_distance(std::slice::from_ref(&driven), std::slice::from_ref(&posed))
            as f64;
        n += 1;
        motion.push_frame(&canonical_frame(&w, &body.rig.handles, &masses));
        prev = Some(w);
    }
    (motion, (100.0 * err / n.max(1) as f64) as f32)
}

/// The windows of a job; Bandai windows are retargeted to the body and normalised (face +Z, start above the
/// origin).
fn job_windows(job: &Job, body: &Body) -> Result<Vec<(usize, Clip)>> {
    windows(job.clip.frame_count(), MIN_FRAMES, MAX_FRAMES, STRIDE)
        .into_iter()
        .map(|r| {
            let w = Clip {
                name: job.clip.name.clone(),
                fps: job.clip.fps,
                frames: job.clip.frames[r.clone()].to_vec(),
            };
            let w = match (job.retarget, &body.retarget) {
                (true, Some(r)) => r.clip(&w)?,
                (true, None) => retargeted_clip(&body.skeleton.skeleton, &w)?,
                (false, _) => w,
            };
            Ok((r.start, w))
        })
        .collect()
}

/// The procedural humanoid of `seed` as the motion data has it.
pub fn procedural_humanoid(seed: u64) -> Result<crate::characters::Procedural> {
    crate::characters::generate(
        seed,
        &crate::characters::Options {
            kind: Some(crate::characters::Kind::Humanoid),
            vertices: Some(PROCEDURAL_VERTICES),
        },
    )
}

/// Builds the cache. `cancel` stops it between clips (nothing is written then).
pub fn build(
    options: &BuildOptions,
    predictor: &HandlePredictor,
    progress: &(dyn Fn(Progress) + Sync),
    cancel: &AtomicBool,
) -> Result<BuildReport> {
    let start = std::time::Instant::now();
    let mut takes: Vec<(String, Take)> = Vec::new();
    let mut unlabelled = Vec::new();
    let found = archives(&options.data);
    if found.is_empty() {
        return Err(Error::invalid(
            "data build",
            format!(
                "no Bandai archives in {}: expected bandai/Bandai-Namco-Research-Motiondataset-{{1,2}}.tar.xz",
                options.data.display()
            ),
        ));
    }
    for a in &found {
        progress(Progress::Stage(format!("reading {}", a.display())));
        let (t, report) = read_archive(a)?;
        unlabelled.extend(report.unlabelled);
        for take in t {
            let source = if take.dataset == "dataset-1" {
                "bandai-1"
            } else {
                "bandai-2"
            };
            takes.push((source.to_string(), take));
        }
    }
    let every = options.take_every.max(1);
    let reference = super::bandai::reference_take(takes.iter().map(|(_, t)| t))
        .cloned()
        .ok_or_else(|| Error::invalid("data build", "the archives hold no labelled takes"))?;
    let mut takes: Vec<(String, Take)> = takes.into_iter().step_by(every).collect();
    // 15 % of the takes are quick one-shot actions of 1–2 s: they hold their last pose to the minimum length.
    let mut padded = 0;
    for (_, t) in &mut takes {
        let n = t.clip.frame_count();
        if (MIN_FRAMES / 2..MIN_FRAMES).contains(&n) {
            let last = t.clip.frames[n - 1].clone();
            t.clip.frames.resize(MIN_FRAMES, last);
            padded += 1;
        }
    }

    progress(Progress::Stage("template bodies and their handles".into()));
    let mut bodies = Vec::new();
    for shape in BodyShape::ALL {
        let c = template_body(&reference.skeleton, &reference.clip.frames[0], shape)?;
        bodies.push(make_body(predictor, shape.id(), "template", "person", &c)?);
    }
    for seed in 1..=options.varied_bodies as u64 {
        let p = Proportions::seeded(seed);
        let c = proportioned_body(&reference.skeleton, &reference.clip.frames[0], &p)?;
        bodies.push(make_body(predictor, &p.id, "template", "person", &c)?);
    }
    if options.procedural_humanoids > 0 {
        progress(Progress::Stage(format!(
            "{} procedural humanoids and their handles",
            options.procedural_humanoids
        )));
    }
    for seed in 0..options.procedural_humanoids as u64 {
        let p = procedural_humanoid(seed)?;
        let mut body = make_body(predictor, &p.name, "procedural", "person", &p.character)?;
        body.retarget = Some(HumanoidRetarget::new(
            &body.skeleton.skeleton,
            &reference.skeleton,
            &reference.clip.frames[0],
        )?);
        bodies.push(body);
    }
    let varied = 2..2 + options.varied_bodies + options.procedural_humanoids;
    // Quaternius: each character with its own clips.
    let quaternius_characters = if options.quaternius {
        progress(Progress::Stage(
            "Quaternius characters and their handles".into(),
        ));
        load_quaternius(&options.data, predictor, &mut Vec::new())?
    } else {
        Vec::new()
    };
    let mut q_clips: Vec<(String, usize, Vec<CaptionedClip>)> = Vec::new();
    for (rel, body, clips) in quaternius_characters {
        q_clips.push((rel, bodies.len(), clips));
        bodies.push(body);
    }
    let mut jobs: Vec<Job> = Vec::new();
    let mut skipped = Vec::new();
    for (source, t) in &takes {
        // A raise's captions are made again per window once its motion says how high the hands go.
        let Some(captions) = bandai_captions(
            &t.content,
            &t.style,
            &t.id,
            CAPTIONS_PER_TAKE,
            Reach::Unmeasured,
        ) else {
            skipped.push(format!(
                "{}: no phrasing for {}/{}",
                t.id, t.content, t.style
            ));
            continue;
        };
        if t.skeleton.names != bodies[0].skeleton.skeleton.names {
            skipped.push(format!("{}: a different skeleton", t.id));
            continue;
        }
        if t.clip.frame_count() < MIN_FRAMES {
            skipped.push(format!(
                "{}: {} frames, shorter than {MIN_FRAMES}",
                t.id,
                t.clip.frame_count()
            ));
            continue;
        }
        // Which bodies a take plays on, stable across builds.
        let h = super::captions::hash(&t.id);
        // (body, mirrored) pairs; see `BuildOptions::varied_bodies`.
        let plays = if varied.is_empty() || Split::of_take(&t.id) != Split::Train {
            vec![(0, false), (1, false)]
        } else {
            let b = varied.start + (h >> 1) as usize % varied.len();
            vec![((h & 1) as usize, false), (b, bodies[b].mirror.is_some())]
        };
        for (b, mirror) in plays {
            jobs.push(Job {
                take: t.id.clone(),
                source: if source == "bandai-1" {
                    "bandai-1"
                } else {
                    "bandai-2"
                },
                body: b,
                captions: if mirror {
                    captions.iter().map(|c| mirrored_caption(c)).collect()
                } else {
                    captions.clone()
                },
                clip: &t.clip,
                retarget: true,
                mirror,
            });
        }
    }
    for (rel, b, clips) in &q_clips {
        for (clip, caption) in clips {
            jobs.push(Job {
                take: format!("{rel}|{}", clip.name),
                source: "quaternius",
                body: *b,
                captions: vec![caption.clone()],
                clip,
                retarget: false,
                mirror: false,
            });
        }
    }

    progress(Progress::Stage(format!("fitting {} clips", jobs.len())));
    let results: Mutex<Vec<Option<Vec<FittedWindow>>>> =
        Mutex::new((0..jobs.len()).map(|_| None).collect());
    let next = std::sync::atomic::AtomicUsize::new(0);
    let done = std::sync::atomic::AtomicUsize::new(0);
    std::thread::scope(|s| {
        for _ in 0..options.threads.max(1) {
            s.spawn(|| {
                loop {
                    if cancel.load(Ordering::Relaxed) {
                        return;
                    }
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(job) = jobs.get(i) else { return };
                    let body = &bodies[job.body];
                    // A window that cannot be retargeted is reported, not fatal.
                    let out: Vec<_> = match job_windows(job, body) {
                        Ok(ws) => ws
                            .into_iter()
                            .map(|(start, w)| {
                                let (m, e) = fit_window(body, &w, options.fit, job.mirror);
                                (start, m, e)
                            })
                            .collect(),
                        Err(e) => {
                            tracing::warn!("{}: {e}", job.take);
                            Vec::new()
                        }
                    };
                    if let Ok(mut r) = results.lock() {
                        r[i] = Some(out);
                    }
                    let d = done.fetch_add(1, Ordering::Relaxed) + 1;
                    progress(Progress::Clips {
                        done: d,
                        total: jobs.len(),
                    });
                }
            });
        }
    });
    if cancel.load(Ordering::Relaxed) {
        return Err(Error::invalid("data build", "cancelled"));
    }
    let results = results
        .into_inner()
        .map_err(|_| Error::invalid("data build", "a worker failed"))?;

    progress(Progress::Stage(format!(
        "writing {}",
        options.out.display()
    )));
    let mut writer = CacheWriter::new(&options.out)?;
    for b in &mut bodies {
        b.entry.file = writer.write_body(
            &b.entry.id,
            &BodyRig {
                rest: b.rest_n.clone(),
                triangles: b.triangles.clone(),
                rig: b.rig.clone(),
            },
        )?;
    }
    let mut items = Vec::new();
    let mut probes = super::reach::Probes::default();
    for (job, out) in jobs.iter().zip(results) {
        let split = split_of(job);
        for (start, m, e) in out.unwrap_or_default() {
            let body = &bodies[job.body];
            let reach = probes.reach(
                &job.take,
                job.mirror,
                || &m,
                &body.entry.id,
                || {
                    Some(BodyRig {
                        rest: body.rest_n.clone(),
                        triangles: body.triangles.clone(),
                        rig: body.rig.clone(),
                    })
                },
            );
            let captions = match reach {
                Reach::Unmeasured => None,
                reach => bandai_window_captions(&job.take, job.mirror, reach),
            }
            .unwrap_or_else(|| job.captions.clone());
            let offset = writer.push_motion(&m);
            items.push(Item {
                id: format!(
                    "{}{}#{}@{start}",
                    job.take,
                    if job.mirror { "~mirrored" } else { "" },
                    bodies[job.body].entry.id
                ),
                take: job.take.clone(),
                source: job.source.to_string(),
                body: bodies[job.body].entry.id.clone(),
                split,
                captions,
                start,
                frames: m.frame_count(),
                offset,
                fit_error_pct: e,
            });
        }
    }
    let k = predictor.config.handles;
    let seconds = start.elapsed().as_secs_f64();
    let index = writer.finish(Index {
        version: INDEX_VERSION,
        fps: FPS,
        handle_count: k,
        stride: HandleMotion::stride(k),
        bodies: bodies.into_iter().map(|b| b.entry).collect(),
        items,
        mean: Vec::new(),
        std: Vec::new(),
        build: BuildInfo {
            seconds,
            data: options.data.display().to_string(),
            handle_weights: options.handle_weights.clone(),
            command: options.command.clone(),
        },
    })?;
    Ok(BuildReport {
        index,
        seconds,
        unlabelled,
        skipped,
        padded,
    })
}

/// Rewrites the captions of a built cache's Bandai windows as this build would make them (new phrasings,
/// mirrored windows with their sides swapped) without refitting anything: `(windows recaptioned, distinct
/// captions)`.
pub fn recaption(dir: &Path) -> Result<(usize, usize)> {
    let ipath = dir.join("index.json");
    let mut index: Index = serde_json::from_slice(&crate::error::read_file(&ipath)?)
        .map_err(|e| Error::format(&ipath, "index", e.to_string()))?;
    let cache = super::cache::Cache::open(dir)?;
    let mut probes = super::reach::Probes::default();
    let mut changed = 0;
    for item in index
        .items
        .iter_mut()
        .filter(|it| it.source.starts_with("bandai"))
    {
        let mirrored = item.id.contains("~mirrored");
        let reach = probes.reach(
            &item.take,
            mirrored,
            || cache.motion(item),
            &item.body,
            || cache.body(&item.body).ok().map(|(_, b)| b),
        );
        let Some(captions) = bandai_window_captions(&item.take, mirrored, reach) else {
            continue;
        };
        item.captions = captions;
        changed += 1;
    }
    let distinct: std::collections::HashSet<&String> =
        index.items.iter().flat_map(|it| &it.captions).collect();
    let distinct = distinct.len();
    let json = serde_json::to_vec_pretty(&index)
        .map_err(|e| Error::format(&ipath, "index", e.to_string()))?;
    crate::error::write_atomic(&ipath, &json)?;
    Ok((changed, distinct))
}

/// A Bandai window's captions: its take's, phrased for how high its hands go, sides swapped where the
/// window is the take's mirror image.
fn bandai_window_captions(take: &str, mirrored: bool, reach: Reach) -> Option<Vec<String>> {
    let captions = super::captions::captions_of_take_id(take, CAPTIONS_PER_TAKE, reach)?;
    Some(if mirrored {
        captions.iter().map(|c| mirrored_caption(c)).collect()
    } else {
        captions
    })
}

/// Bandai takes split by take id. Quaternius characters of the handle predictor's validation packs are
/// unseen characters: their clips go to validation or test (by take id); the others train.
fn split_of(job: &Job) -> Split {
    if job.source != "quaternius" {
        return Split::of_take(&job.take);
    }
    let pack = job.take.split('/').next().unwrap_or("");
    if crate::handles::data::VALIDATION_PACKS.contains(&pack) {
        Split::of_held_out_take(&job.take)
    } else {
        Split::Train
    }
}

type CaptionedClip = (Clip, String);
/// `(first frame, motion, fit error in % of height)`.
type FittedWindow = (usize, HandleMotion, f32);
type QuaterniusCharacter = (String, Body, Vec<CaptionedClip>);

fn load_quaternius(
    data: &Path,
    predictor: &HandlePredictor,
    skipped: &mut Vec<String>,
) -> Result<Vec<QuaterniusCharacter>> {
    let q = data.join("quaternius");
    let manifest = crate::error::read_file(&q.join("manifest.tsv"))?;
    let text = String::from_utf8_lossy(&manifest);
    let mut out = Vec::new();
    for line in text.lines().skip(1) {
        let rel = line.split('\t').next().unwrap_or("");
        if rel.is_empty()
            || (rel.starts_with("cute_fish_pack/")
                && !crate::handles::data::FISH_KEPT.contains(&rel))
        {
            continue;
        }
        let c = match crate::mesh::load(&q.join(rel)) {
            Ok(c) => c,
            Err(e) => {
                skipped.push(format!("{rel}: {e}"));
                continue;
            }
        };
        let Some(rig) = &c.rig else {
            skipped.push(format!("{rel}: no skeleton"));
            continue;
        };
        let kind = character_kind(rel);
        let clips: Vec<CaptionedClip> = rig
            .clips
            .iter()
            .filter_map(|clip| {
                let caption = quaternius_caption(&kind, &clip.name)?;
                let clip = lengthen(clip);
                (clip.frame_count() >= MIN_FRAMES).then_some((clip, caption))
            })
            .collect();
        if clips.is_empty() {
            skipped.push(format!(
                "{rel}: no motion clip of ≥ {MIN_FRAMES} frames with a caption"
            ));
            continue;
        }
        let body = make_body(predictor, rel, "quaternius", &kind, &c)?;
        out.push((rel.to_string(), body, clips));
    }
    Ok(out)
}

/// Quaternius clips are short loops and one-shot actions (often under 2 s). A cycle (walk, run, swim, fly,
/// idle …) is repeated to at least 4 s; a one-shot action holds its last frame to [`MIN_FRAMES`].
pub fn lengthen(clip: &Clip) -> Clip {
    let n = clip.frame_count();
    if n == 0 {
        return clip.clone();
    }
    let name = clip.name.to_ascii_lowercase();
    let cyclic = ["walk", "run", "swim", "gallop", "fly", "idle", "dance"]
        .iter()
        .any(|k| name.contains(k))
        && !name.contains("jump");
    let mut frames = clip.frames.clone();
    if cyclic && n >= 2 {
        // A loop's last frame repeats its first: skip it when wrapping.
        let period = n - 1;
        while frames.len() < 4 * FPS as usize {
            let i = frames.len() % period;
            frames.push(clip.frames[i].clone());
        }
    } else {
        while frames.len() < MIN_FRAMES {
            frames.push(clip.frames[n - 1].clone());
        }
    }
    Clip {
        frames,
        ..clip.clone()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_symmetric_body_mirrors_onto_itself_and_a_lopsided_one_is_refused() {
        let half = [
            Vec3::new(0.1, 0.2, 0.0),
            Vec3::new(0.3, 0.5, 0.1),
            Vec3::new(0.05, 0.9, -0.1),
        ];
        let mut pts: Vec<Vec3> = half.iter().map(|p| *p + Vec3::X * 0.5).collect();
        pts.extend(half.iter().map(|p| Vec3::new(0.5 - p.x, p.y, p.z)));
        let m = mirror_map(&pts).expect("symmetric");
        assert!((m.plane - 0.5).abs() < 1e-6);
        assert_eq!(m.partner, vec![3, 4, 5, 0, 1, 2]);
        let mut lopsided = pts.clone();
        lopsided[0].y += 0.2;
        assert!(mirror_map(&lopsided).is_none());
    }
}
