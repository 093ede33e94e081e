//! Per-prompt checks (diffusion issue): prompts taken from held-out test clips' captions, generated on
//! three characters kept out of training, each tested for what the words promise. The same tests run on
//! the real test clips (on the template bodies) as a reference: a check the data itself fails is a bad
//! check, not a bad model.
//!
//! Conventions: characters face +Z with +Y up, so their left is +X and turning left is a positive turn
//! about +Y. Distances are in body heights, shown in metres of a 1.7 m person.

use glam::Vec3;
use std::collections::BTreeSet;
use std::sync::atomic::AtomicBool;

use crate::data::cache::BodyRig;
use crate::data::cache::{Cache, Item, Split};
use crate::diffusion::MotionDiffusion;
use crate::diffusion::sample::{Request, SampleOptions, Sampler, sample_batch};
use crate::error::{Error, Result};
use crate::motion::feet::Feet;
use crate::motion::{HandleMotion, HandleRig, best_fit_rigid, blend};
use crate::text::TextEncoder;

/// Metres per body height for the figures shown.
pub const PERSON_M: f32 = 1.7;

/// The characters the checks generate on: humanoids the model never trained on.
pub const CHARACTERS: [&str; 3] = [
    "mech_pack/George.glb",
    "single_knight_pack/KnightCharacter.glb",
    "cyberpunk_pack/Character.glb",
];

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Check {
    /// "raise the left hand": the left arm's highest point rises above the top of the head.
    LeftHandUp,
    /// "raise the right hand": the same for the right hand (so left and right are told apart).
    RightHandUp,
    /// "walk forward": the body moves ≥ 1 m along its first facing in 4 s.
    WalkForward,
    /// "walk forward", its feet: they take turns, one standing while another swings
    /// ([`crate::motion::feet::Gait::stepping`] ≥ [`STEPPING`]), rather than shuffle forward together.
    WalkSteps,
    /// "run": the body moves faster than with the walk prompts (same character, same seeds).
    RunFaster,
    /// "turn left": the facing turns left (≥ 30°).
    TurnLeft,
}

impl Check {
    pub const ALL: [Check; 6] = [
        Check::LeftHandUp,
        Check::RightHandUp,
        Check::WalkForward,
        Check::WalkSteps,
        Check::RunFaster,
        Check::TurnLeft,
    ];

    /// The Bandai content label whose test clips give the prompts.
    fn label(self) -> &'static str {
        match self {
            Check::LeftHandUp => "raise-up-left-hand",
            Check::RightHandUp => "raise-up-right-hand",
            Check::WalkForward | Check::WalkSteps => "walk",
            Check::RunFaster => "run",
            Check::TurnLeft => "walk-turn-left",
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Check::LeftHandUp => "raise the left hand: left hand above the head",
            Check::RightHandUp => "raise the right hand: right hand above the head",
            Check::WalkForward => "walk forward: ≥ 1 m along the facing in 4 s",
            Check::WalkSteps => "walk steps: the feet take turns (stepping ≥ 0.5)",
            Check::RunFaster => "run: faster than walk (net m/s)",
            Check::TurnLeft => "turn left: facing turns ≥ 30° left",
        }
    }

    /// Prompts phrased away from every training caption (no caption generator makes them: tested), for
    /// `Phrasing::HeldOut`.
    pub fn held_out(self) -> &'static [&'static str] {
        match self {
            Check::LeftHandUp => &[
                "somebody lifts the left arm up over their head",
                "the figure stretches its left hand toward the sky",
                "a person shoots the left arm straight up",
                "with the left hand, a woman reaches as high as she can",
                "an old man puts his left hand up in the air",
                "a kid sticks the left hand up to ask a question",
            ],
            Check::RightHandUp => &[
                "somebody lifts the right arm up over their head",
                "the figure stretches its right hand toward the sky",
                "a person shoots the right arm straight up",
                "with the right hand, a woman reaches as high as she can",
                "an old man puts his right hand up in the air",
                "a kid sticks the right hand up to ask a question",
            ],
            Check::WalkForward | Check::WalkSteps => &[
                "a man strides along",
                "someone goes for a stroll straight ahead",
                "the character marches forward",
                "a person steps forward one foot after the other",
                "a woman wanders ahead calmly",
                "an old man shuffles forwards",
            ],
            Check::RunFaster => &[
                "a man sprints forward as fast as he can",
                "someone rushes ahead at full tilt",
                "a person hurries forward running",
                "the runner bolts straight ahead",
                "a woman races forward in a hurry",
                "a kid runs off quickly",
            ],
            Check::TurnLeft => &[
                "a person walks and then heads off to their left",
                "someone changes direction to the left while walking",
                "a man strolls forward and bends his path leftward",
                "walking, the character swings around to the left",
                "a woman walks and takes the next left",
                "the figure walks ahead, then wheels to its left",
            ],
        }
    }

    fn seconds(self) -> f32 {
        match self {
            Check::LeftHandUp | Check::RightHandUp => 6.0,
            _ => 4.0,
        }
    }
}

fn label_of(take: &str) -> &str {
    take.split('_').nth(1).unwrap_or("")
}

/// Mesh regions a check follows, chosen on the rest mesh (facing +Z, height 1): the left and right arms
/// (vertices further than 0.15 from the vertical axis, left = +X), the head (the top 8 % near the axis)
/// and the torso (a band around the hips and chest near the axis). Vertices, not handles: a predicted
/// handle need not be one clean part.
pub struct Probe {
    rest: Vec<Vec3>,
    rig: HandleRig,
    handles: Vec<Vec3>,
    /// Ranges into `rest`: left arm, right arm, head, torso.
    parts: [std::ops::Range<usize>; 4],
    /// The whole body: its rest mesh and its rig as the motions end on it (rest turns included).
    body_rest: Vec<Vec3>,
    body_rig: HandleRig,
    /// Its feet, where it stands on two or more, and the legs that make them step.
    feet: Option<Feet>,
    legs: Option<crate::motion::steps::Legs>,
}

impl Probe {
    pub fn new(body: &BodyRig) -> Result<Self> {
        let rest = &body.rest;
        let top = rest.iter().map(|p| p.y).fold(f32::NEG_INFINITY, f32::max);
        let select = |keep: &dyn Fn(&Vec3) -> bool| -> Vec<usize> {
            (0..rest.len()).filter(|&v| keep(&rest[v])).collect()
        };
        let sets = [
            select(&|p| p.x > 0.15),
            select(&|p| p.x < -0.15),
            select(&|p| p.x.abs() < 0.1 && p.y > top - 0.08),
            select(&|p| p.x.abs() < 0.12 && (-0.05..0.2).contains(&p.y)),
        ];
        if let Some(i) = sets.iter().position(|s| s.len() < 3) {
            return Err(Error::invalid(
                "prompt checks",
                format!(
                    "the body has no {} vertices where a standing figure facing +Z has them",
                    ["left arm", "right arm", "head", "torso"][i]
                ),
            ));
        }
        let mut chosen = Vec::new();
        let mut parts = [0..0, 0..0, 0..0, 0..0];
        for (part, set) in parts.iter_mut().zip(&sets) {
            *part = chosen.len()..chosen.len() + set.len();
            chosen.extend(set);
        }
        let rig = HandleRig {
            names: body.rig.names.clone(),
            handles: body.rig.handles.clone(),
            weights: chosen
                .iter()
                .flat_map(|&v| body.rig.row(v).to_vec())
                .collect(),
            blend: body.rig.blend.as_ref().map(|_| {
                chosen
                    .iter()
                    .flat_map(|&v| body.rig.blend_row(v).to_vec())
                    .collect()
            }),
            chains: Vec::new(),
            skeleton_joints: Vec::new(),
            rest_turns: Vec::new(),
            twins: Vec::new(),
        };
        let feet = Feet::new(rest, &body.rig);
        let legs =
            (feet.as_ref()).and_then(|f| crate::motion::steps::Legs::new(rest, &body.rig, f));
        Ok(Self {
            rest: chosen.iter().map(|&v| rest[v]).collect(),
            handles: body.rig.handles.clone(),
            parts,
            rig,
            feet,
            legs,
            body_rest: rest.clone(),
            body_rig: body.rig.clone(),
        })
    }

    /// `m` with its feet stepping (where `steps`) and kept from sliding, as `tapmo animate` does by
    /// default (unchanged for a body with fewer than two feet).
    fn plant(&self, m: &HandleMotion, steps: bool) -> HandleMotion {
        let legs = self.legs.as_ref().filter(|_| steps);
        match &self.feet {
            Some(f) => {
                crate::motion::steps::footwork(f, legs, &self.body_rest, &self.body_rig, m, &[])
            }
            None => m.clone(),
        }
    }

    /// How the feet of `m` take turns ([`crate::motion::feet::Gait::stepping`]); NaN where the body has
    /// fewer than two feet or they do not carry it.
    fn stepping(&self, m: &HandleMotion) -> f32 {
        (self.feet.as_ref())
            .and_then(|feet| feet.gait(&self.body_rest, &self.body_rig, m))
            .map_or(f32::NAN, |g| g.stepping)
    }

    /// Per frame: highest left-arm point, highest right-arm point, highest head point, torso centre,
    /// torso facing (unit, horizontal), torso up (unit).
    fn track(&self, m: &HandleMotion) -> Vec<[Vec3; 6]> {
        let [left, right, head, torso] = self.parts.clone();
        let torso_rest = &self.rest[torso.clone()];
        let ones = vec![1.0; torso_rest.len()];
        let highest = |p: &[Vec3]| {
            p.iter()
                .copied()
                .max_by(|a, b| a.y.total_cmp(&b.y))
                .unwrap_or(Vec3::ZERO)
        };
        (0..m.frame_count())
            .map(|f| {
                let world = m.frame(f).world_rigids(&self.handles);
                let p = blend(&self.rest, &self.rig, &world);
                let t = &p[torso.clone()];
                let fit = best_fit_rigid(torso_rest, t, &ones, None);
                let z = fit.rotation * Vec3::Z;
                let centre = t.iter().copied().sum::<Vec3>() / t.len() as f32;
                [
                    highest(&p[left.clone()]),
                    highest(&p[right.clone()]),
                    highest(&p[head.clone()]),
                    centre,
                    Vec3::new(z.x, 0.0, z.z).normalize_or_zero(),
                    fit.rotation * Vec3::Y,
                ]
            })
            .collect()
    }
}

/// The figure a check tests, for one motion: metres above the head, metres forward, metres per second,
/// degrees turned left. Position and facing are averaged over the first and last quarter-second. A
/// raise counts only frames where the torso stands within 45° of upright: none, and the figure is −∞
/// (printed "-inf": the body never stood).
pub fn figure(check: Check, m: &HandleMotion, probe: &Probe) -> f32 {
    figure_of(check, &probe.track(m), m, probe)
}

/// [`figure`] of a motion, given its [`Probe::track`].
fn figure_of(check: Check, t: &[[Vec3; 6]], m: &HandleMotion, probe: &Probe) -> f32 {
    let fps = m.fps;
    let n = t.len();
    if n < 2 {
        return f32::NAN;
    }
    let span = ((fps / 4.0) as usize).clamp(1, n.div_ceil(2));
    let average = |frames: std::ops::Range<usize>, i: usize| {
        let c = frames.len().max(1) as f32;
        frames.map(|f| t[f][i]).sum::<Vec3>() / c
    };
    let (first, last) = (0..span, n - span..n);
    match check {
        Check::LeftHandUp | Check::RightHandUp => {
            let hand = if check == Check::LeftHandUp { 0 } else { 1 };
            // Only while the torso stands within 45° of upright: a body that tumbles over lifts a
            // hand above its head without raising it (mech George with free elbows, session 27).
            t.iter()
                .filter(|p| p[5].y >= UPRIGHT_COS)
                .map(|p| p[hand].y - p[2].y)
                .fold(f32::NEG_INFINITY, f32::max)
                * PERSON_M
        }
        Check::WalkSteps => probe.stepping(m),
        Check::WalkForward => {
            let end = n.min((4.0 * fps) as usize + 1);
            let d = average(end.saturating_sub(span)..end, 3) - average(first.clone(), 3);
            d.dot(average(first, 4).normalize_or_zero()) * PERSON_M
        }
        Check::RunFaster => {
            let d = average(last.clone(), 3) - average(first.clone(), 3);
            let seconds = (last.start - first.start) as f32 / fps;
            Vec3::new(d.x, 0.0, d.z).length() / seconds.max(1e-6) * PERSON_M
        }
        Check::TurnLeft => {
            let a = average(first, 4).normalize_or_zero();
            let b = average(last, 4).normalize_or_zero();
            // Signed angle about +Y from a to b: positive towards +X (the character's left).
            (a.z * b.x - a.x * b.z).atan2(a.dot(b)).to_degrees()
        }
    }
}

/// The least [`crate::motion::feet::Gait::stepping`] of a walk that steps: one foot stands while the
/// other swings for at least half of the feet's travel.
pub const STEPPING: f32 = 0.5;

/// The cosine of the most a torso may lean for a raised hand to count (45°).
const UPRIGHT_COS: f32 = std::f32::consts::FRAC_1_SQRT_2;

/// Whether the torso lies tilted past 45° from upright in any frame of `m`: a body that falls over
/// while it raises a hand, whatever the figure says.
pub fn fell(m: &HandleMotion, probe: &Probe) -> bool {
    fell_of(&probe.track(m))
}

/// [`fell`] of a motion's [`Probe::track`].
fn fell_of(t: &[[Vec3; 6]]) -> bool {
    t.iter().any(|p| p[5].y < UPRIGHT_COS)
}

/// Whether a motion's [`figure`] passes its check (a run against the walks' median speed).
pub fn passes(check: Check, value: f32, walk_speed: Option<f32>) -> bool {
    match check {
        Check::LeftHandUp | Check::RightHandUp => value > 0.0,
        Check::WalkForward => value >= 1.0,
        Check::WalkSteps => value >= STEPPING,
        Check::RunFaster => walk_speed.is_some_and(|w| value > w),
        Check::TurnLeft => value >= 30.0,
    }
}

/// One cell: how many motions pass of how many, their median figure, and how many fell
/// ([`fell`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cell {
    pub passed: usize,
    pub total: usize,
    pub median: f32,
    pub fell: usize,
}

/// One row of the table: the check, its prompts, and per column (real clips, the same closed, then each character)
/// how many pass out of how many, with the median figure.
pub struct Row {
    pub check: Check,
    pub prompts: Vec<String>,
    pub columns: Vec<Cell>,
    /// The generated motions that did not pass: `(character, prompt, figure)`, indices into the
    /// characters and `prompts`.
    pub failed: Vec<(usize, usize, f32)>,
}

fn median(v: &mut [f32]) -> f32 {
    v.sort_by(f32::total_cmp);
    if v.is_empty() {
        f32::NAN
    } else {
        v[v.len() / 2]
    }
}

/// Where a check's prompts come from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Phrasing {
    /// The first captions of the test split's clips (phrased as the training captions are).
    #[default]
    TestCaptions,
    /// [`Check::held_out`]: phrasings no training caption uses.
    HeldOut,
}

/// One character of the checks, as the sampler and the finishing passes see it.
struct CheckBody {
    shape: Vec<f32>,
    /// What the checks measure on it.
    probe: Probe,
    /// The sampler's closing of its joints.
    joints: crate::motion::Articulation,
    /// The closing after its rest turns, where it has some.
    closing: Option<crate::motion::Articulation>,
    /// On a rig that carries its character's own skin, the closing at its skeleton's joints last, as
    /// `generate_on_mesh` closes it.
    at_skeleton: Option<crate::motion::Articulation>,
}

/// The checks' characters rigged again by this predictor, with its skin options (the cache's bodies
/// carry the rigs they were built with): what `tapmo eval --prompts-only --limbs` measures.
pub struct Rerig<'a> {
    pub predictor: &'a crate::handles::HandlePredictor,
    /// The training data (`../shared/data`), where a Quaternius character's own file is read so that
    /// its skeleton can give its parts (`SkinOptions::joint_parts`), as `tapmo animate` rigs that
    /// file; `None`, or the file absent, rigs the cache's mesh alone.
    pub data: Option<&'a std::path::Path>,
}

impl Rerig<'_> {
    /// The character `entry` rigged again: `(rig in the cache's units, shape feature, how)`.
    fn rig(
        &self,
        entry: &crate::data::cache::BodyEntry,
        body: &crate::data::cache::BodyRig,
    ) -> Result<(crate::motion::HandleRig, Vec<f32>, &'static str)> {
        let own = (self.data)
            .filter(|_| entry.source == "quaternius" && self.predictor.skin().joint_parts)
            .and_then(|data| {
                crate::data::build::quaternius_body_mesh(data, &entry.id)
                    .inspect_err(|e| eprintln!("{}: its own file not read: {e}", entry.id))
                    .ok()
            })
            .filter(|(mesh, _)| mesh.positions.len() == body.rest.len());
        if let Some((mesh, skeleton)) = own {
            let p = (self.predictor).predict_character(
                &mesh,
                Some(&skeleton),
                crate::handles::UpAxis::Y,
            )?;
            if p.limbs.from_joints > 0 {
                // Into the cache's units, as its body was.
                let norm = crate::mesh::Normalization::from_points(&mesh.positions);
                let mut rig = p.rig;
                rig.handles = norm.apply(&rig.handles);
                for t in &mut rig.rest_turns {
                    t.pivot = norm.normalized_from_world(t.pivot);
                }
                for j in &mut rig.skeleton_joints {
                    j.pivot = norm.normalized_from_world(j.pivot);
                }
                return Ok((rig, p.shape_feature, "parts from its skeleton"));
            }
        }
        let normals = crate::mesh::Mesh::compute_normals(&body.rest, &body.triangles);
        let n = body.triangles.len();
        let mesh = crate::mesh::Mesh {
            positions: body.rest.clone(),
            normals,
            uvs: Vec::new(),
            triangles: body.triangles.clone(),
            groups: vec![crate::mesh::Group {
                name: entry.id.clone(),
                triangles: 0..n,
                material: 0,
            }],
            materials: vec![crate::mesh::Material::default()],
        };
        let p = self.predictor.predict(&mesh, crate::handles::UpAxis::Y)?;
        Ok((p.rig, p.shape_feature, "predicted"))
    }
}

/// Runs every check: `prompts` captions per check, one seed each, on `characters` (cache body ids;
/// [`CHARACTERS`] by default; rigged again when `rerig` says, their motions turned onto rigs with rest
/// turns as `tapmo animate` does, and their planted feet kept from sliding where `plant_feet`, stepping
/// where `step_feet` too, as `tapmo animate` does by default).
#[allow(clippy::too_many_arguments)]
pub fn run(
    cache: &Cache,
    characters: &[&str],
    model: &MotionDiffusion,
    encoder: &dyn TextEncoder,
    prompts_per_check: usize,
    phrasing: Phrasing,
    options: &SampleOptions,
    rerig: Option<&Rerig<'_>>,
    plant_feet: bool,
    step_feet: bool,
) -> Result<Vec<Row>> {
    let tests: Vec<&Item> = cache.items(Split::Test).collect();
    let mut bodies = Vec::new();
    for &id in characters {
        let (entry, mut rig) = cache.body(id)?;
        let mut shape = entry.shape_feature.clone();
        if let Some(r) = rerig {
            let (rerigged, feature, how) = r.rig(entry, &rig)?;
            eprintln!("{id}: rigged again, {how}");
            shape = feature;
            rig.rig = rerigged;
        }
        // The sampler closes the joints of the rig the network knows; rest turns come after.
        let joints = rig.sampler_closing(&options.joints);
        let network = crate::handles::chains::folded(&rig.rig);
        let closing = (!rig.rig.rest_turns.is_empty())
            .then(|| crate::diffusion::animate::turn_closing(&rig.rest, &network, &options.joints));
        let at_skeleton =
            crate::motion::Articulation::at_skeleton(&rig.rest, &rig.rig, &options.joints);
        bodies.push(CheckBody {
            shape,
            probe: Probe::new(&rig)?,
            joints,
            closing,
            at_skeleton,
        });
    }
    let mut rows = Vec::new();
    let mut walk_speeds: Vec<Vec<f32>> = Vec::new();
    let mut probes: std::collections::HashMap<String, (Probe, crate::motion::Articulation)> =
        Default::default();
    for check in Check::ALL {
        let clips: Vec<&&Item> = tests
            .iter()
            .filter(|it| label_of(&it.take) == check.label() && it.body.starts_with("template"))
            .collect();
        if clips.is_empty() {
            // A small cache (`--take-every`) may lack a label: its row says 0/0 rather than failing all.
            eprintln!(
                "prompt checks: the test split has no {} clips on template bodies: row left empty",
                check.label()
            );
            rows.push(Row {
                check,
                prompts: Vec::new(),
                failed: Vec::new(),
                columns: vec![
                    Cell {
                        passed: 0,
                        total: 0,
                        median: f32::NAN,
                        fell: 0,
                    };
                    2 + characters.len()
                ],
            });
            continue;
        }
        // The real clips, on their own template bodies, and the same clips with their joints closed as
        // the sampler closes a finished motion (its joint options, whatever `articulate` says): what
        // the representation keeps of a move once its handles may not part.
        let mut real_and_closed = |it: &Item| -> Result<(f32, f32, bool, bool)> {
            if !probes.contains_key(&it.body) {
                let body = cache.body(&it.body)?.1;
                let joints = body.sampler_closing(&options.joints);
                probes.insert(it.body.clone(), (Probe::new(&body)?, joints));
            }
            let (probe, joints) = &probes[&it.body];
            let motion = cache.motion(it);
            let shut = joints.project(&motion, None);
            let (raw, closed) = (probe.track(&motion), probe.track(&shut));
            Ok((
                figure_of(check, &raw, &motion, probe),
                figure_of(check, &closed, &shut, probe),
                fell_of(&raw),
                fell_of(&closed),
            ))
        };
        // A run is faster than the median walk of the same kind: real, or closed.
        let (real_walk, closed_walk) = if check == Check::RunFaster {
            let (mut raw, mut shut) = (Vec::new(), Vec::new());
            for it in tests
                .iter()
                .filter(|it| label_of(&it.take) == "walk" && it.body.starts_with("template"))
            {
                let (r, c, _, _) = real_and_closed(it)?;
                raw.push(r);
                shut.push(c);
            }
            (Some(median(&mut raw)), Some(median(&mut shut)))
        } else {
            (None, None)
        };
        let (mut real, mut closed) = (Vec::new(), Vec::new());
        let (mut real_pass, mut closed_pass) = (0, 0);
        let (mut real_fell, mut closed_fell) = (0, 0);
        // A raise's captions say how high its hands go (`data::reach`): the prompts come from the
        // clips that themselves pass.
        let mut prompt_clips = Vec::new();
        for it in &clips {
            let (v, c, fv, fc) = real_and_closed(it)?;
            let pass = passes(check, v, real_walk);
            if pass || !matches!(check, Check::LeftHandUp | Check::RightHandUp) {
                prompt_clips.push(*it);
            }
            real_pass += pass as usize;
            closed_pass += passes(check, c, closed_walk) as usize;
            real_fell += fv as usize;
            closed_fell += fc as usize;
            real.push(v);
            closed.push(c);
        }
        let mut columns = vec![
            Cell {
                passed: real_pass,
                total: real.len(),
                median: median(&mut real),
                fell: real_fell,
            },
            Cell {
                passed: closed_pass,
                total: closed.len(),
                median: median(&mut closed),
                fell: closed_fell,
            },
        ];
        if prompt_clips.is_empty() {
            prompt_clips = clips.clone();
        }
        let captions: BTreeSet<&str> = prompt_clips
            .iter()
            .filter_map(|it| it.captions.first().map(String::as_str))
            .collect();
        let captions: Vec<&str> = match phrasing {
            Phrasing::TestCaptions => captions.into_iter().collect(),
            Phrasing::HeldOut => check.held_out().to_vec(),
        };
        let count = prompts_per_check.clamp(1, captions.len());
        let prompts: Vec<String> = (0..count)
            .map(|k| captions[k * captions.len() / count].to_string())
            .collect();
        let feats =
            encoder.encode_batch(&prompts.iter().map(String::as_str).collect::<Vec<_>>())?;
        let frames =
            ((check.seconds() * crate::rig::FPS) as usize).min(model.meta.config.max_frames);
        let mut speeds_now = Vec::new();
        let mut failed = Vec::new();
        for (c, body) in bodies.iter().enumerate() {
            let CheckBody {
                shape,
                probe: rig,
                joints,
                closing,
                at_skeleton,
            } = body;
            let turned = &rig.body_rig;
            let requests: Vec<Request> = feats
                .iter()
                .enumerate()
                .map(|(k, text)| Request {
                    text,
                    shape,
                    lock: None,
                    frames,
                    seed: options.seed + k as u64,
                    articulation: Some(joints),
                })
                .collect();
            let mut motions =
                sample_batch(model, &requests, options, &AtomicBool::new(false), None)?;
            if !turned.rest_turns.is_empty() {
                for m in &mut motions {
                    *m = crate::diffusion::animate::turned_onto_rig(
                        turned,
                        m,
                        closing.as_ref(),
                        None,
                    );
                }
            }
            if let Some(a) = at_skeleton {
                for m in &mut motions {
                    *m = a.project(m, None);
                }
            }
            if plant_feet {
                for m in &mut motions {
                    *m = rig.plant(m, step_feet);
                }
            }
            let tracks: Vec<Vec<[Vec3; 6]>> = motions.iter().map(|m| rig.track(m)).collect();
            let mut values: Vec<f32> = (tracks.iter().zip(&motions))
                .map(|(t, m)| figure_of(check, t, m, rig))
                .collect();
            let passed: Vec<bool> = (values.iter().enumerate())
                .map(|(k, v)| {
                    let walk = walk_speeds
                        .get(c)
                        .and_then(|w| w.get(k % w.len().max(1)))
                        .copied();
                    passes(check, *v, walk)
                })
                .collect();
            let pass = passed.iter().filter(|&&p| p).count();
            failed.extend(
                (passed.iter().zip(&values).enumerate())
                    .filter(|(_, (p, _))| !**p)
                    .map(|(k, (_, v))| (c, k, *v)),
            );
            if check == Check::WalkForward {
                speeds_now.push(
                    (tracks.iter().zip(&motions))
                        .map(|(t, m)| figure_of(Check::RunFaster, t, m, rig))
                        .collect::<Vec<f32>>(),
                );
            }
            columns.push(Cell {
                passed: pass,
                total: values.len(),
                median: median(&mut values),
                fell: tracks.iter().filter(|t| fell_of(t)).count(),
            });
        }
        if check == Check::WalkForward {
            walk_speeds = speeds_now;
        }
        rows.push(Row {
            check,
            prompts,
            columns,
            failed,
        });
    }
    Ok(rows)
}

/// A bend limit in degrees, or "off".
fn limit(l: Option<f32>) -> String {
    l.map_or("off".into(), |r| format!("{:.0}°", r.to_degrees()))
}

/// The table in Markdown, then the prompts used.
pub fn report(rows: &[Row], characters: &[&str], options: &SampleOptions) -> String {
    let mut s = format!(
        "{:?} {} steps, guidance {}{}, seeds {}…, joints closed {:?} (bend limit {}, shoulders {}, elbows {}, held {:?}); cells: passed / total (median figure: m above the head, m forward, m/s, degrees left; how many of them fell: the torso past 45° from upright in some frame).\n\n| check | real test clips | real clips, joints closed |",
        options.sampler,
        options.steps,
        options.guidance,
        crate::eval::bench::guidance_interval_note(options.guidance_interval),
        options.seed,
        options.articulate,
        limit(options.joints.limit),
        options
            .joints
            .shoulder_limit
            .map_or("as the others".into(), limit),
        options
            .joints
            .elbow_limit
            .map_or("as the others".into(), limit),
        options.joints.limits_at,
    );
    for c in characters {
        s += &format!(" {} |", c.trim_end_matches(".glb"));
    }
    s += "\n|---|---:|---:|";
    s += &"---:|".repeat(characters.len());
    s += "\n";
    for r in rows {
        s += &format!("| {} |", r.check.name());
        for c in &r.columns {
            let fell = if c.fell > 0 {
                format!("; {} fell", c.fell)
            } else {
                String::new()
            };
            s += &format!(" {}/{} ({:.2}{fell}) |", c.passed, c.total, c.median);
        }
        s += "\n";
    }
    s += "\nPrompts:\n";
    for r in rows {
        s += &format!(
            "- {}: {}\n",
            r.check.label(),
            r.prompts
                .iter()
                .map(|p| format!("\"{p}\""))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    s += "\nDid not pass (character: prompt, figure):\n";
    for r in rows.iter().filter(|r| !r.failed.is_empty()) {
        let each: Vec<String> = (r.failed.iter())
            .map(|&(c, k, v)| {
                let who = characters
                    .get(c)
                    .map_or("?", |c| c.trim_end_matches(".glb"));
                let prompt = r.prompts.get(k).map_or("?", String::as_str);
                format!("{who}: \"{prompt}\" ({v:.2})")
            })
            .collect();
        s += &format!("- {}: {}\n", r.check.label(), each.join("; "));
    }
    s
}

/// The options the checks sample with by default.
pub fn default_options(steps: usize, guidance: f32, seed: u64) -> SampleOptions {
    SampleOptions {
        steps,
        guidance,
        seed,
        sampler: Sampler::Ddim,
        ..Default::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A cross of points standing at the origin, facing +Z: a torso column, a head on top, arms out
    /// at shoulder height; handle 0 holds the body, handle 1 the left arm.
    fn cross() -> BodyRig {
        let mut rest = Vec::new();
        let mut weights = Vec::new();
        for i in 0..10 {
            let y = -0.05 + 0.025 * i as f32;
            rest.push(Vec3::new(0.0, y, 0.0));
            rest.push(Vec3::new(0.05, y, 0.02));
            weights.extend([1.0, 0.0, 1.0, 0.0]);
        }
        for i in 0..4 {
            let x = 0.02 * i as f32;
            rest.push(Vec3::new(x - 0.03, 0.5, 0.0));
            weights.extend([1.0, 0.0]);
        }
        for i in 0..6 {
            let x = 0.2 + 0.05 * i as f32;
            rest.push(Vec3::new(x, 0.3, 0.0));
            rest.push(Vec3::new(-x, 0.3, 0.0));
            weights.extend([0.0, 1.0, 1.0, 0.0]);
        }
        let rig = HandleRig {
            names: vec!["body".into(), "arm".into()],
            handles: vec![Vec3::new(0.0, 0.2, 0.0), Vec3::new(0.3, 0.3, 0.0)],
            weights,
            blend: None,
            chains: Vec::new(),
            skeleton_joints: Vec::new(),
            rest_turns: Vec::new(),
            twins: Vec::new(),
        };
        BodyRig {
            rest,
            triangles: Vec::new(),
            rig,
        }
    }

    #[test]
    fn a_hand_counts_as_raised_only_while_the_body_stands() {
        let probe = Probe::new(&cross()).expect("a standing cross");
        let at_rest = HandleMotion::rest(2, 10, 20.0);
        assert!(figure(Check::LeftHandUp, &at_rest, &probe) < 0.0);
        // The arm lifted up to 0.36 above its rest: the hand ends above the head.
        let mut raised = HandleMotion::new(2, 20.0);
        for f in 0..10 {
            let mut frame = crate::motion::HandleFrame::rest(2);
            frame.local_translation[1] = Vec3::new(0.0, 0.04 * f as f32, 0.0);
            raised.push_frame(&frame);
        }
        let up = figure(Check::LeftHandUp, &raised, &probe);
        assert!(up > 0.0, "{up}");
        assert!(passes(Check::LeftHandUp, up, None));
        // Leaning 30° away from the arm, the arm at rest: still standing, and no hand above the head.
        let mut leaning = HandleMotion::new(2, 20.0);
        for _ in 0..10 {
            let mut frame = crate::motion::HandleFrame::rest(2);
            frame.root_rotation = glam::Mat3::from_rotation_z(-std::f32::consts::PI / 6.0);
            leaning.push_frame(&frame);
        }
        let leant = figure(Check::LeftHandUp, &leaning, &probe);
        assert!(leant.is_finite() && leant < 0.0, "{leant}");
        // The whole body tumbling over from 60° to upside down: the arm ends above the head, but
        // nothing was raised. (Leaning 40°, the arm held out sideways is above the head already.)
        let mut tumbled = HandleMotion::new(2, 20.0);
        for f in 0..10 {
            let mut frame = crate::motion::HandleFrame::rest(2);
            let angle = std::f32::consts::PI * (1.0 + 2.0 * f as f32 / 9.0) / 3.0;
            frame.root_rotation = glam::Mat3::from_rotation_z(angle);
            tumbled.push_frame(&frame);
        }
        let upside_down =
            tumbled.frame(9).world_rigids(&probe.handles)[0].apply(Vec3::new(0.0, 0.5, 0.0));
        assert!(upside_down.y < 0.0, "the head ends below the hips");
        let over = figure(Check::LeftHandUp, &tumbled, &probe);
        assert!(!passes(Check::LeftHandUp, over, None), "{over}");
        // Of these, only the tumble fell.
        assert!(fell(&tumbled, &probe));
        assert!(!fell(&leaning, &probe) && !fell(&raised, &probe) && !fell(&at_rest, &probe));
    }

    #[test]
    fn the_report_names_each_motion_that_did_not_pass() {
        let cell = Cell {
            passed: 1,
            total: 2,
            median: 1.5,
            fell: 0,
        };
        let rows = [Row {
            check: Check::RunFaster,
            prompts: vec!["a man runs".into(), "someone rushes ahead".into()],
            columns: vec![cell; 3],
            failed: vec![(0, 1, 1.12)],
        }];
        let s = report(
            &rows,
            &["mech_pack/George.glb"],
            &default_options(10, 1.5, 1),
        );
        assert!(
            s.contains("- run: mech_pack/George: \"someone rushes ahead\" (1.12)"),
            "{s}"
        );
    }
}
