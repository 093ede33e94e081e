//! The evaluation benchmark: the shipped model and its baselines on one split of the dataset cache, scored
//! by the evaluator (Table 1: R-Precision, FID, MM-Dist, Diversity, MModality) and on the posed meshes
//! (Table 2: ARAP on seen and unseen characters, Handle-FID on the two template bodies, foot sliding,
//! jitter), each a mean over repeats with a 95 % interval.
//!
//! Every generated motion has the length of the real window it stands for and one of its captions; the
//! seed of item `i` in repeat `r` is fixed, so two runs give the same tables.

use glam::Vec3;
use std::collections::{BTreeSet, HashMap, HashSet};
use std::sync::atomic::AtomicBool;

use super::Evaluator;
use super::metrics::{
    diversity, fid, foot_sliding, interval, jitter, mm_dist, mmodality, r_precision,
};
use crate::data::cache::{BodyRig, Cache, Item, Split};
use crate::diffusion::MotionDiffusion;
use crate::diffusion::sample::{Request, SampleOptions, Sampled, Sampler, add_delta, sample_raw};
use crate::error::{Error, Result};
use crate::motion::adapt::{AdaptOptions, Adapter, edges_of, refine};
use crate::motion::smooth::{DEFAULT_SIGMA, smooth};
use crate::motion::{Articulation, HandleMotion, drive_motion};
use crate::text::{TextEncoder, TextFeatures};

const SLIM: &str = "template-slim";
const HEAVY: &str = "template-heavy";
/// Vertices this close to the ground (fraction of the body's height) touch it.
const CONTACT: f32 = 0.01;

#[derive(Clone, Debug)]
pub struct BenchOptions {
    pub split: Split,
    pub repeats: usize,
    pub steps: usize,
    pub guidance: f32,
    /// Where the guidance applies (`SampleOptions::guidance_interval`).
    pub guidance_interval: [f32; 2],
    /// Texts for MModality, and samples per text.
    pub mmodality_texts: usize,
    pub mmodality_samples: usize,
    /// Use at most this many items (spread evenly over the split).
    pub limit: Option<usize>,
    /// Motions per sampler batch.
    pub batch: usize,
    pub seed: u64,
    /// The ARAP refinement of the "Ours + ARAP refinement" row.
    pub refine: AdaptOptions,
    /// How the joints are closed (`motion::articulate`).
    pub joints: crate::motion::articulate::JointOptions,
    /// Where the joints are closed ("Ours" rows and the per-prompt checks).
    pub articulate: crate::diffusion::sample::Articulate,
}

impl Default for BenchOptions {
    fn default() -> Self {
        Self {
            split: Split::Test,
            repeats: 5,
            steps: 50,
            guidance: crate::project::DEFAULT_GUIDANCE,
            guidance_interval: [0.0, 1.0],
            mmodality_texts: 8,
            mmodality_samples: 20,
            limit: None,
            batch: 32,
            seed: 1,
            refine: AdaptOptions::default(),
            joints: Default::default(),
            articulate: Default::default(),
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Method {
    /// The dataset's own motions.
    Real,
    /// The dataset's own motions with their joints closed as the shipped sampler closes them: what the
    /// closing costs a motion that needs no help.
    RealClosed,
    /// The dataset's own motions with their feet stepped and planted as the app does ours: what the
    /// steps cost a motion that already steps.
    RealStepped,
    /// Real motions paired with another window's caption: what R-Precision gives without a link.
    Shuffled,
    /// The shipped model, as the app and `tapmo animate` run it (with the default temporal filter, the
    /// joints between handles closed, and planted feet kept from sliding).
    Ours,
    /// The shipped model with its feet left as the network moves them (`--free-feet`).
    FreeFeet,
    /// The shipped model with its planted feet kept from sliding but its legs as the network moves
    /// them (`--no-steps`).
    NoSteps,
    /// The shipped model with the joints left open (the network's own translations).
    OpenJoints,
    /// The shipped model's raw samples, without the temporal filter.
    Unsmoothed,
    /// The shipped model with its δ head's adaptation added (the opt-in `SampleOptions::adaptation`).
    WithDelta,
    /// Shape conditioning replaced by the mean training shape feature.
    MdmLike,
    /// Generated on the slim template body, the same handle motion applied to the character unchanged.
    Copy,
    /// The shipped model's motion with the ARAP refinement on the character's own mesh (`motion::adapt`).
    Refined,
}

impl Method {
    pub const ALL: [Method; 13] = [
        Method::Real,
        Method::RealClosed,
        Method::RealStepped,
        Method::Shuffled,
        Method::Ours,
        Method::FreeFeet,
        Method::NoSteps,
        Method::OpenJoints,
        Method::Unsmoothed,
        Method::WithDelta,
        Method::Refined,
        Method::MdmLike,
        Method::Copy,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Method::Real => "Real motions",
            Method::RealClosed => "Real motions, joints closed",
            Method::RealStepped => "Real motions, feet stepped and planted",
            Method::Shuffled => "Real, shuffled texts",
            Method::Ours => "Ours",
            Method::FreeFeet => "Ours, feet left sliding",
            Method::NoSteps => "Ours, planted feet without steps",
            Method::OpenJoints => "Ours, joints left open",
            Method::Unsmoothed => "Ours without temporal filter",
            Method::WithDelta => "Ours + δ head (opt-in)",
            Method::MdmLike => "MDM-like (no shape conditioning)",
            Method::Copy => "Copy from template body",
            Method::Refined => "Ours + ARAP refinement",
        }
    }

    fn generates(self) -> bool {
        !matches!(
            self,
            Method::Real | Method::RealClosed | Method::RealStepped | Method::Shuffled
        )
    }
}

/// One repeat's figures of one method; `NaN` where a figure does not apply.
#[derive(Clone, Debug, Default)]
pub struct Scores {
    pub top: [f64; 3],
    pub fid: f64,
    pub mm_dist: f64,
    pub diversity: f64,
    pub mmodality: f64,
    pub arap_seen: f64,
    pub arap_unseen: f64,
    /// Torn edges (`motion::torn_edges`, in %).
    pub torn_seen: f64,
    pub torn_unseen: f64,
    pub handle_fid: f64,
    pub foot_sliding: f64,
    pub jitter: f64,
    /// How the feet take turns where they carry the body (`motion::feet::Gait`), mean over the windows
    /// whose feet do.
    pub stepping: f64,
    /// How high they swing there (share of the height).
    pub lift: f64,
}

struct Body {
    rig: BodyRig,
    joints: Articulation,
    edges: Vec<[u32; 2]>,
    adapter: Adapter,
    shape: Vec<f32>,
    seen: bool,
    ground_y: f32,
    feet: Option<crate::motion::feet::Feet>,
    legs: Option<crate::motion::steps::Legs>,
}

/// What the benchmark reads once: items, bodies, caption features.
pub struct BenchData {
    items: Vec<Item>,
    take_ids: Vec<usize>,
    bodies: HashMap<String, Body>,
    features: HashMap<String, TextFeatures>,
    mean_shape: Vec<f32>,
}

impl BenchData {
    pub fn load(cache: &Cache, encoder: &dyn TextEncoder, options: &BenchOptions) -> Result<Self> {
        let all: Vec<&Item> = cache
            .items(options.split)
            .filter(|it| !it.captions.is_empty())
            .collect();
        if all.is_empty() {
            return Err(Error::invalid(
                "eval",
                format!("the cache has no captioned {} items", options.split.name()),
            ));
        }
        let keep = options.limit.unwrap_or(all.len()).clamp(1, all.len());
        let items: Vec<Item> = (0..keep)
            .map(|i| all[i * all.len() / keep].clone())
            .collect();
        let mut takes: HashMap<&str, usize> = HashMap::new();
        let take_ids = items
            .iter()
            .map(|it| {
                let n = takes.len();
                *takes.entry(it.take.as_str()).or_insert(n)
            })
            .collect();
        let trained: HashSet<&str> = cache
            .items(Split::Train)
            .map(|it| it.body.as_str())
            .collect();
        let mut need: BTreeSet<&str> = items.iter().map(|it| it.body.as_str()).collect();
        need.insert(SLIM);
        let mut bodies = HashMap::new();
        for id in need {
            let (entry, rig) = cache.body(id)?;
            let ground_y = rig.rest.iter().map(|p| p.y).fold(f32::INFINITY, f32::min);
            let edges = edges_of(&rig.triangles);
            let feet = crate::motion::feet::Feet::new(&rig.rest, &rig.rig);
            let legs = (feet.as_ref())
                .and_then(|f| crate::motion::steps::Legs::new(&rig.rest, &rig.rig, f));
            bodies.insert(
                id.to_string(),
                Body {
                    adapter: Adapter::new(&rig.rest, &edges, &rig.rig, options.refine),
                    joints: Articulation::configured(&rig.rest, &rig.rig, &options.joints),
                    edges,
                    shape: entry.shape_feature.clone(),
                    seen: trained.contains(id),
                    ground_y,
                    feet,
                    legs,
                    rig,
                },
            );
        }
        let trained_shapes: Vec<&Vec<f32>> = cache
            .index
            .bodies
            .iter()
            .filter(|b| trained.contains(b.id.as_str()))
            .map(|b| &b.shape_feature)
            .collect();
        let d = trained_shapes.first().map(|s| s.len()).unwrap_or(0);
        let mean_shape = (0..d)
            .map(|j| trained_shapes.iter().map(|s| s[j]).sum::<f32>() / trained_shapes.len() as f32)
            .collect();
        let captions: BTreeSet<&str> = items
            .iter()
            .flat_map(|it| it.captions.iter().map(String::as_str))
            .collect();
        let captions: Vec<&str> = captions.into_iter().collect();
        let mut features = HashMap::new();
        for chunk in captions.chunks(64) {
            for (c, f) in chunk.iter().zip(encoder.encode_batch(chunk)?) {
                features.insert(c.to_string(), f);
            }
        }
        Ok(Self {
            items,
            take_ids,
            bodies,
            features,
            mean_shape,
        })
    }

    pub fn len(&self) -> usize {
        self.items.len()
    }

    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }

    fn body(&self, id: &str) -> Result<&Body> {
        self.bodies
            .get(id)
            .ok_or_else(|| Error::invalid("eval", format!("body {id} was not loaded")))
    }
}

/// A caption of item `i` for repeat `r` (varies with the repeat, fixed for the pair).
fn caption(item: &Item, i: usize, r: usize) -> &str {
    let h = (i as u64)
        .wrapping_mul(0x9E37_79B9)
        .wrapping_add(r as u64 * 7919);
    &item.captions[(h % item.captions.len() as u64) as usize]
}

/// One generation job: a caption on a body's shape feature, at a length and seed.
struct Job<'a> {
    text: &'a TextFeatures,
    shape: &'a [f32],
    frames: usize,
    seed: u64,
    /// The body's joints, closed at every step (`None`: left open).
    joints: Option<&'a Articulation>,
}

/// " at noise levels LO–HI" where the guidance does not apply everywhere.
pub fn guidance_interval_note([lo, hi]: [f32; 2]) -> String {
    if lo <= 0.0 && hi >= 1.0 {
        String::new()
    } else {
        format!(" at noise levels {lo}–{hi}")
    }
}

fn run_jobs(
    model: &MotionDiffusion,
    jobs: &[Job],
    options: &BenchOptions,
    progress: &mut dyn FnMut(usize),
) -> Result<Vec<Sampled>> {
    // Raw samples; the filter is applied after, so the unfiltered row costs nothing.
    let sample = SampleOptions {
        steps: options.steps,
        guidance: options.guidance,
        guidance_interval: options.guidance_interval,
        sampler: Sampler::Ddim,
        smoothing: 0.0,
        // The final closing comes after the filter, in `generate_repeat`.
        articulate: options.articulate,
        ..Default::default()
    };
    let cancel = AtomicBool::new(false);
    let max = model.meta.config.max_frames;
    let mut out = Vec::with_capacity(jobs.len());
    // Similar lengths together, so a batch pads little.
    let mut order: Vec<usize> = (0..jobs.len()).collect();
    order.sort_by_key(|&i| jobs[i].frames);
    let mut slots: Vec<Option<Sampled>> = (0..jobs.len()).map(|_| None).collect();
    for chunk in order.chunks(options.batch.max(1)) {
        let requests: Vec<Request> = chunk
            .iter()
            .map(|&i| Request {
                text: jobs[i].text,
                shape: jobs[i].shape,
                lock: None,
                frames: jobs[i].frames.clamp(1, max),
                seed: jobs[i].seed,
                articulation: jobs[i].joints,
            })
            .collect();
        let motions = sample_raw(model, &requests, &sample, &cancel, None)?;
        for (&i, m) in chunk.iter().zip(motions) {
            slots[i] = Some(m);
        }
        progress(chunk.len());
    }
    for s in slots {
        out.push(s.ok_or_else(|| Error::invalid("eval", "a generation job returned nothing"))?);
    }
    Ok(out)
}

/// Whether a row adds δ: as the app does by default (`SampleOptions::adaptation`); never the copy
/// baseline, whose δ was made for the template body.
fn applies_delta(method: Method) -> bool {
    method != Method::Copy && SampleOptions::default().adaptation
}

/// A sample with the δ head's adaptation added (when the model has a trained one).
fn with_delta(s: &Sampled) -> HandleMotion {
    let mut m = s.motion.clone();
    if let Some(d) = &s.delta {
        add_delta(&mut m, d, None);
    }
    m
}

/// Everything one repeat produced.
struct RepeatMotions {
    motions: HashMap<Method, Vec<HandleMotion>>,
    /// MModality samples per generating method: texts × samples.
    multi: HashMap<Method, Vec<Vec<HandleMotion>>>,
}

/// Runs the benchmark; `progress(done, total)` counts generated motions.
pub fn run(
    data: &BenchData,
    model: &MotionDiffusion,
    evaluator: &Evaluator,
    cache: &Cache,
    options: &BenchOptions,
    mut progress: impl FnMut(usize, usize),
) -> Result<HashMap<Method, Vec<Scores>>> {
    let n = data.items.len();
    let real: Vec<HandleMotion> = data.items.iter().map(|it| cache.motion(it)).collect();
    let real_refs: Vec<&HandleMotion> = real.iter().collect();
    let real_emb = evaluator.embed_motions(&real_refs)?;
    let real_geometry = geometry(data, &real, &real)?;
    let real_closed: Vec<HandleMotion> = data
        .items
        .iter()
        .zip(&real)
        .map(|(it, m)| Ok(data.body(&it.body)?.joints.project(m, None)))
        .collect::<Result<_>>()?;
    let real_closed_emb = evaluator.embed_motions(&real_closed.iter().collect::<Vec<_>>())?;
    let real_closed_geometry = geometry(data, &real_closed, &real)?;
    let real_stepped: Vec<HandleMotion> = (data.items.iter().zip(&real))
        .map(|(it, m)| {
            let b = data.body(&it.body)?;
            Ok(match &b.feet {
                Some(f) => crate::motion::steps::footwork(
                    f,
                    b.legs.as_ref(),
                    &b.rig.rest,
                    &b.rig.rig,
                    m,
                    &[],
                ),
                None => m.clone(),
            })
        })
        .collect::<Result<_>>()?;
    let real_stepped_emb = evaluator.embed_motions(&real_stepped.iter().collect::<Vec<_>>())?;
    let real_stepped_geometry = geometry(data, &real_stepped, &real)?;
    let slim_items = data.items.iter().filter(|it| it.body == SLIM).count();
    let mm_texts = mmodality_items(data, options.mmodality_texts);
    let per_repeat = 3 * n + (n - slim_items) + 4 * mm_texts.len() * options.mmodality_samples;
    let total = per_repeat * options.repeats;
    let mut done = 0usize;
    let mut scores: HashMap<Method, Vec<Scores>> = HashMap::new();
    for r in 0..options.repeats {
        let texts: Vec<&TextFeatures> = data
            .items
            .iter()
            .enumerate()
            .map(|(i, it)| {
                data.features
                    .get(caption(it, i, r))
                    .ok_or_else(|| Error::invalid("eval", "a caption was not encoded"))
            })
            .collect::<Result<_>>()?;
        let text_emb = evaluator.embed_texts(
            &texts
                .iter()
                .map(|t| t.pooled.as_slice())
                .collect::<Vec<_>>(),
        )?;
        let seed = |i: usize| options.seed + 1_000_003 * r as u64 + i as u64;
        let mut tick = |k: usize| {
            done += k;
            progress(done, total);
        };
        let rm = generate_repeat(data, model, options, &texts, &mm_texts, r, &seed, &mut tick)?;
        // Shuffled: each motion against the text of the next item in a seeded permutation.
        let mut perm: Vec<usize> = (0..n).collect();
        crate::diffusion::schedule::Normal::new(options.seed + r as u64).shuffle(&mut perm);
        let mut shuffled_text = vec![Vec::new(); n];
        for (a, b) in perm.iter().zip(perm.iter().cycle().skip(1)) {
            shuffled_text[*a] = text_emb[*b].clone();
        }
        let pool_seed = options.seed + 31 * r as u64;
        for method in Method::ALL {
            let (emb, text, geo) = match method {
                Method::Real => (real_emb.clone(), &text_emb, Some(real_geometry.clone())),
                Method::RealClosed => (
                    real_closed_emb.clone(),
                    &text_emb,
                    Some(real_closed_geometry.clone()),
                ),
                Method::RealStepped => (
                    real_stepped_emb.clone(),
                    &text_emb,
                    Some(real_stepped_geometry.clone()),
                ),
                Method::Shuffled => (real_emb.clone(), &shuffled_text, None),
                _ => {
                    let m = rm.motions.get(&method).ok_or_else(|| {
                        Error::invalid("eval", format!("{} made no motions", method.name()))
                    })?;
                    let refs: Vec<&HandleMotion> = m.iter().collect();
                    (
                        evaluator.embed_motions(&refs)?,
                        &text_emb,
                        Some(geometry(data, m, &real)?),
                    )
                }
            };
            let top = r_precision(&emb, text, &data.take_ids, 32, pool_seed);
            let mmod = match rm.multi.get(&method) {
                Some(groups) => {
                    let mut emb_groups = Vec::new();
                    for g in groups {
                        emb_groups.push(evaluator.embed_motions(&g.iter().collect::<Vec<_>>())?);
                    }
                    mmodality(&emb_groups, 10, pool_seed) as f64
                }
                None => f64::NAN,
            };
            let g = geo.unwrap_or_default();
            scores.entry(method).or_default().push(Scores {
                top: top.map(f64::from),
                fid: fid(&emb, &real_emb),
                mm_dist: mm_dist(&emb, text) as f64,
                diversity: diversity(&emb, 300, pool_seed) as f64,
                mmodality: mmod,
                ..g
            });
        }
    }
    Ok(scores)
}

/// Items whose captions are used for MModality: the first window of `count` distinct takes, spread out.
fn mmodality_items(data: &BenchData, count: usize) -> Vec<usize> {
    let mut seen = HashSet::new();
    let firsts: Vec<usize> = (0..data.items.len())
        .filter(|&i| seen.insert(data.take_ids[i]))
        .collect();
    let count = count.min(firsts.len());
    (0..count)
        .map(|k| firsts[k * firsts.len() / count])
        .collect()
}

#[allow(clippy::too_many_arguments)]
fn generate_repeat(
    data: &BenchData,
    model: &MotionDiffusion,
    options: &BenchOptions,
    texts: &[&TextFeatures],
    mm_items: &[usize],
    r: usize,
    seed: &dyn Fn(usize) -> u64,
    tick: &mut dyn FnMut(usize),
) -> Result<RepeatMotions> {
    let slim = data.body(SLIM)?;
    let mut motions = HashMap::new();
    let mut multi = HashMap::new();
    for method in [
        Method::Ours,
        Method::OpenJoints,
        Method::MdmLike,
        Method::Copy,
    ] {
        // The shipped path closes the joints; the baselines stay as they were.
        let joints_of = |it: &Item| -> Result<Option<&Articulation>> {
            Ok(match method {
                Method::Ours => Some(&data.body(&it.body)?.joints),
                _ => None,
            })
        };
        let shape_of = |it: &Item| -> Result<&[f32]> {
            Ok(match method {
                Method::MdmLike => &data.mean_shape,
                Method::Copy => &slim.shape,
                _ => &data.body(&it.body)?.shape,
            })
        };
        let mut jobs = Vec::new();
        let mut job_of = Vec::new();
        for (i, it) in data.items.iter().enumerate() {
            // On the slim body the copy baseline is the model itself: reuse its motion.
            if method == Method::Copy && it.body == SLIM {
                continue;
            }
            job_of.push(i);
            jobs.push(Job {
                text: texts[i],
                shape: shape_of(it)?,
                frames: it.frames,
                seed: seed(i),
                joints: joints_of(it)?,
            });
        }
        let made = run_jobs(model, &jobs, options, tick)?;
        let mut out: Vec<Option<HandleMotion>> = vec![None; data.items.len()];
        let mut raw: Vec<Option<HandleMotion>> = vec![None; data.items.len()];
        for (i, s) in job_of.into_iter().zip(made) {
            // The copy baseline moves the template's motion unchanged: δ was made for the template.
            out[i] = Some(if applies_delta(method) {
                with_delta(&s)
            } else {
                s.motion.clone()
            });
            raw[i] = Some(with_delta(&s));
        }
        if method == Method::Ours {
            let with: Vec<HandleMotion> = raw.into_iter().flatten().collect();
            motions.insert(Method::WithDelta, with);
        }
        if method == Method::Copy {
            let ours: &Vec<HandleMotion> = motions.get(&Method::Ours).ok_or_else(|| {
                Error::invalid("eval", "the copy baseline needs the model's motions")
            })?;
            for (i, it) in data.items.iter().enumerate() {
                if it.body == SLIM {
                    out[i] = Some(ours[i].clone());
                }
            }
        }
        let out: Vec<HandleMotion> = out
            .into_iter()
            .map(|m| m.ok_or_else(|| Error::invalid("eval", "an item got no motion")))
            .collect::<Result<_>>()?;
        motions.insert(method, out);
        // MModality: many seeds of one caption.
        let mut jobs = Vec::new();
        for &i in mm_items {
            let it = &data.items[i];
            for s in 0..options.mmodality_samples {
                jobs.push(Job {
                    text: texts[i],
                    shape: shape_of(it)?,
                    frames: it.frames,
                    seed: seed(i) ^ (0xA5A5_0000 + s as u64 + 100 * r as u64),
                    joints: joints_of(it)?,
                });
            }
        }
        let made = run_jobs(model, &jobs, options, tick)?;
        let group = |f: &dyn Fn(&Sampled) -> HandleMotion| -> Vec<Vec<HandleMotion>> {
            made.chunks(options.mmodality_samples.max(1))
                .map(|g| g.iter().map(f).collect())
                .collect()
        };
        if method == Method::Ours {
            multi.insert(Method::WithDelta, group(&with_delta));
        }
        multi.insert(
            method,
            group(&|s| {
                if applies_delta(method) {
                    with_delta(s)
                } else {
                    s.motion.clone()
                }
            }),
        );
    }
    let filter = |m: &HandleMotion| smooth(m, DEFAULT_SIGMA, None);
    for method in [
        Method::Ours,
        Method::OpenJoints,
        Method::WithDelta,
        Method::MdmLike,
        Method::Copy,
    ] {
        if let Some(raw) = motions.remove(&method) {
            if method == Method::Ours {
                motions.insert(Method::Unsmoothed, raw.clone());
            }
            motions.insert(method, raw.iter().map(filter).collect());
        }
        if let Some(raw) = multi.remove(&method) {
            if method == Method::Ours {
                multi.insert(Method::Unsmoothed, raw.clone());
            }
            let g: Vec<Vec<HandleMotion>> =
                raw.iter().map(|g| g.iter().map(filter).collect()).collect();
            multi.insert(method, g);
        }
    }
    // As the sampler does for the app: the joints are closed once more after the filter.
    if let Some(ours) = motions.get_mut(&Method::Ours) {
        for (it, m) in data.items.iter().zip(ours.iter_mut()) {
            *m = data.body(&it.body)?.joints.project(m, None);
        }
    }
    if let Some(groups) = multi.get_mut(&Method::Ours) {
        for (&i, g) in mm_items.iter().zip(groups.iter_mut()) {
            let joints = &data.body(&data.items[i].body)?.joints;
            for m in g.iter_mut() {
                *m = joints.project(m, None);
            }
        }
    }
    // The refinement runs on each item's own mesh, after the filter (as the app does).
    let ours = motions
        .get(&Method::Ours)
        .ok_or_else(|| Error::invalid("eval", "the model made no motions"))?;
    let refined = data
        .items
        .iter()
        .zip(ours)
        .map(|(it, m)| Ok(refine(&data.body(&it.body)?.adapter, m, &[])))
        .collect::<Result<Vec<_>>>()?;
    motions.insert(Method::Refined, refined);
    if let Some(groups) = multi.get(&Method::Ours) {
        let refined = mm_items
            .iter()
            .zip(groups)
            .map(|(&i, g)| {
                let a = &data.body(&data.items[i].body)?.adapter;
                Ok(g.iter().map(|m| refine(a, m, &[])).collect())
            })
            .collect::<Result<Vec<Vec<HandleMotion>>>>()?;
        multi.insert(Method::Refined, refined);
    }
    // Last, as the app does: feet that step and are kept from sliding, on ours and on the refined
    // motions; ours before it, and planted without the steps, apart.
    let plant = |body: &str, m: &HandleMotion, steps: bool| -> Result<HandleMotion> {
        let b = data.body(body)?;
        let legs = b.legs.as_ref().filter(|_| steps);
        Ok(match &b.feet {
            Some(f) => crate::motion::steps::footwork(f, legs, &b.rig.rest, &b.rig.rig, m, &[]),
            None => m.clone(),
        })
    };
    for method in [Method::Ours, Method::Refined] {
        if let Some(set) = motions.remove(&method) {
            let planted = |steps: bool| {
                (data.items.iter().zip(&set))
                    .map(|(it, m)| plant(&it.body, m, steps))
                    .collect::<Result<Vec<_>>>()
            };
            if method == Method::Ours {
                motions.insert(Method::NoSteps, planted(false)?);
            }
            motions.insert(method, planted(true)?);
            if method == Method::Ours {
                motions.insert(Method::FreeFeet, set);
            }
        }
        if let Some(groups) = multi.remove(&method) {
            let planted = |steps: bool| {
                (mm_items.iter().zip(&groups))
                    .map(|(&i, g)| {
                        (g.iter())
                            .map(|m| plant(&data.items[i].body, m, steps))
                            .collect()
                    })
                    .collect::<Result<Vec<Vec<HandleMotion>>>>()
            };
            if method == Method::Ours {
                multi.insert(Method::NoSteps, planted(false)?);
            }
            multi.insert(method, planted(true)?);
            if method == Method::Ours {
                multi.insert(Method::FreeFeet, groups);
            }
        }
    }
    Ok(RepeatMotions { motions, multi })
}

/// Feature vectors of one set (FID's input).
type Features = Vec<Vec<f32>>;

/// Table 2 figures of motions on their items' bodies; `real` gives Handle-FID's reference.
fn geometry(data: &BenchData, motions: &[HandleMotion], real: &[HandleMotion]) -> Result<Scores> {
    let (mut seen, mut unseen) = (Vec::new(), Vec::new());
    let (mut torn_seen, mut torn_unseen) = (Vec::new(), Vec::new());
    let (mut slide, mut jit) = (Vec::new(), Vec::new());
    let (mut stepping, mut lift) = (Vec::new(), Vec::new());
    let mut handle_sets: HashMap<&str, (Features, Features)> = HashMap::new();
    for ((it, m), real_m) in data.items.iter().zip(motions).zip(real) {
        let body = data.body(&it.body)?;
        let rig = &body.rig.rig;
        let frames = drive_motion(&body.rig.rest, rig, m);
        let a = crate::motion::arap_loss(&body.edges, &body.rig.rest, &frames) as f64;
        let t = 100.0 * crate::motion::torn_edges(&body.edges, &body.rig.rest, &frames) as f64;
        if body.seen {
            seen.push(a);
            torn_seen.push(t);
        } else {
            unseen.push(a);
            torn_unseen.push(t);
        }
        if let Some(s) = foot_sliding(&frames, body.ground_y, CONTACT, m.fps) {
            slide.push(s as f64);
        }
        if let Some(g) = (body.feet.as_ref()).and_then(|f| f.gait(&body.rig.rest, rig, m)) {
            stepping.push(g.stepping as f64);
            lift.push(g.lift as f64);
        }
        let tracks: Vec<Vec<Vec3>> = (0..m.frame_count())
            .map(|f| m.handle_positions(f, &rig.handles))
            .collect();
        jit.push(jitter(&tracks, m.fps) as f64);
        if it.body == SLIM || it.body == HEAVY {
            let sets = handle_sets
                .entry(if it.body == SLIM { SLIM } else { HEAVY })
                .or_default();
            sets.0.extend(relative_handles(&tracks));
            let real_tracks: Vec<Vec<Vec3>> = (0..real_m.frame_count())
                .map(|f| real_m.handle_positions(f, &rig.handles))
                .collect();
            sets.1.extend(relative_handles(&real_tracks));
        }
    }
    let mean = |v: &[f64]| {
        if v.is_empty() {
            f64::NAN
        } else {
            v.iter().sum::<f64>() / v.len() as f64
        }
    };
    let fids: Vec<f64> = handle_sets.values().map(|(g, r)| fid(g, r)).collect();
    Ok(Scores {
        arap_seen: mean(&seen),
        arap_unseen: mean(&unseen),
        torn_seen: mean(&torn_seen),
        torn_unseen: mean(&torn_unseen),
        handle_fid: mean(&fids),
        foot_sliding: mean(&slide),
        jitter: mean(&jit),
        stepping: mean(&stepping),
        lift: mean(&lift),
        ..Default::default()
    })
}

/// Per frame, every handle's position relative to the root handle (flattened `3K`): the body's shape in
/// motion, without where it walked to.
fn relative_handles(tracks: &[Vec<Vec3>]) -> Vec<Vec<f32>> {
    tracks
        .iter()
        .map(|hs| {
            let root = hs.first().copied().unwrap_or(Vec3::ZERO);
            hs.iter().flat_map(|h| (*h - root).to_array()).collect()
        })
        .collect()
}

fn cell(values: &[f64], digits: usize) -> String {
    let (m, h) = interval(values);
    if !m.is_finite() {
        "–".into()
    } else if h == 0.0 {
        format!("{m:.digits$}")
    } else {
        format!("{m:.digits$} ± {h:.digits$}")
    }
}

/// The two tables in Markdown.
pub fn report(
    scores: &HashMap<Method, Vec<Scores>>,
    options: &BenchOptions,
    items: usize,
) -> String {
    let mut s = format!(
        "Split `{}`, {items} windows, {} repeat(s), DDIM {} steps, guidance {}{}; mean ± 95 % interval over repeats.\n\n",
        options.split.name(),
        options.repeats,
        options.steps,
        options.guidance,
        guidance_interval_note(options.guidance_interval)
    );
    s += "### Table 1 — motion quality (evaluator space)\n\n";
    s += "| method | R-Prec top-1 ↑ | top-2 ↑ | top-3 ↑ | FID ↓ | MM-Dist ↓ | Diversity → | MModality ↑ |\n";
    s += "|---|---:|---:|---:|---:|---:|---:|---:|\n";
    let col = |v: &[Scores], f: &dyn Fn(&Scores) -> f64| v.iter().map(f).collect::<Vec<f64>>();
    for m in Method::ALL {
        let Some(v) = scores.get(&m) else { continue };
        s += &format!(
            "| {} | {} | {} | {} | {} | {} | {} | {} |\n",
            m.name(),
            cell(&col(v, &|x| x.top[0]), 3),
            cell(&col(v, &|x| x.top[1]), 3),
            cell(&col(v, &|x| x.top[2]), 3),
            cell(&col(v, &|x| x.fid), 3),
            cell(&col(v, &|x| x.mm_dist), 3),
            cell(&col(v, &|x| x.diversity), 3),
            cell(&col(v, &|x| x.mmodality), 3),
        );
    }
    s += "\n### Table 2 — geometry (positions in units of the body's height h)\n\n";
    s += "| method | ARAP seen ↓ | ARAP unseen ↓ | torn % seen ↓ | torn % unseen ↓ | Handle-FID ×10³ ↓ | foot sliding (h/s) ↓ | jitter (h/s³) ↓ | stepping → | lift (% h) → |\n";
    s += "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
    for m in Method::ALL {
        let Some(v) = scores.get(&m) else { continue };
        if !(m.generates() || matches!(m, Method::Real | Method::RealClosed | Method::RealStepped))
        {
            continue;
        }
        s += &format!(
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |\n",
            m.name(),
            cell(&col(v, &|x| x.arap_seen), 3),
            cell(&col(v, &|x| x.arap_unseen), 3),
            cell(&col(v, &|x| x.torn_seen), 2),
            cell(&col(v, &|x| x.torn_unseen), 2),
            cell(&col(v, &|x| x.handle_fid * 1e3), 3),
            cell(&col(v, &|x| x.foot_sliding), 3),
            cell(&col(v, &|x| x.jitter), 1),
            cell(&col(v, &|x| x.stepping), 3),
            cell(&col(v, &|x| x.lift * 100.0), 2),
        );
    }
    s += NOTES;
    let r = &options.refine;
    s += &format!(
        "- This run's ARAP refinement: damping {}, tolerance {} of the rest length, {} Gauss–Newton steps, ≤ {} edges.\n",
        r.damping, r.tolerance, r.iterations, r.max_edges
    );
    s
}

const NOTES: &str = "
- Table 1 embeds motions and texts with the shipped evaluator (`assets/models/evaluator.bpk`); R-Precision
  ranks each motion's own caption among 32 captions of distinct takes; FID is against the real windows'
  embeddings (so 0 for the real motions by construction); Diversity over 300 pairs (closer to the real
  value is better); MModality over 20 samples of each of a few captions, 10 pairs each. The evaluator
  reads every handle, those that hold no vertex too: a pass that moves an empty handle moves these
  figures without changing the mesh (`docs/EVAL.md`, session 37).
- ARAP: Σ over the mesh's edges of (length at frame n − rest length)², averaged over frames and windows, on
  the normalised body (height 1). Seen = bodies with training windows (the template bodies and the
  Quaternius characters trained on), unseen = characters kept out of training. Handle-FID: Fréchet distance
  between per-frame handle positions relative to the root handle (3K values), generated vs real, on each
  template body; the mean of the two. Foot sliding: mean horizontal speed of vertices within 1 % of the
  height of the rest mesh's lowest point in two consecutive frames. Jitter: mean |jerk| of handle centres.
  Stepping and lift (`motion::feet::Gait`, bodies with two feet or more, over the frames where the feet
  move along the ground at over 0.2 h/s on average): 1 − Σ slowest foot's speed / Σ mean foot speed (near
  1 when one foot stands while another swings, near 0 when they shuffle along together), and how high each
  foot's lowest point swings there (90th less 10th percentile); closer to the real motions' is better.
- Torn %: the share of the mesh's triangle edges whose length is beyond 1.5× or below 1/1.5 of the rest
  length, averaged over frames and windows.
- Ours closes the joints between handles that share vertices (`motion::articulate`) after the filter, as
  the app and `tapmo animate` do by default; \"joints left open\" is the same model without it (the
  default before). MDM-like and Copy are left open.
- Ours, MDM-like and Copy carry the default temporal filter (Gaussian, σ = 1 frame, `motion::smooth`) as
  the app and `tapmo animate` apply it; \"without temporal filter\" is the same samples raw.
- Ours is the denoiser named above the tables (the shipped one unless `--weights` says) as the app and
  `tapmo animate` run it by default (the δ head off); \"Ours + δ
  head\" is the same samples with the head's adaptation added (local handle translations, fine-tuned on ARAP
  pseudo-labels; equal to ours when the head is untrained). Ours + ARAP refinement optimises δ on each
  character's own mesh after sampling (`motion::adapt`: Gauss–Newton per frame over ≤ 6000 edges, edge
  changes within a tolerance free), as the app's \"fix distortion\" does; its settings are printed below
  the tables.
- MDM-like is an inference-time ablation: the shape token gets the mean shape feature of the training
  bodies, with no separately trained shape-blind model.
- Copy: motions generated on the slim template body (its shape feature), then the same handle motion is
  applied to each character's own rig unchanged.
- Ours and its refinement end, as the app does, with the feet stepping where the body travels on legs
  (`motion::steps`) and planted (`motion::feet`); \"planted feet without steps\" skips the steps, \"feet left
  sliding\" both; \"Real motions, feet stepped and planted\" puts the dataset's own motions through the same
  two passes.
";
