//! Articulation: handles that share vertices move as one body.
//!
//! The motion representation gives every handle a free local translation `τ_k` beside its rotation, so a
//! small error in either detaches a limb from its neighbour and the vertices they share are torn between
//! two places. A skeleton cannot do that: a child's translation follows from its parent's rotation.
//!
//! Here the same holds for any rig, without a skeleton. Two handles `a`, `b` meet where their weights
//! overlap: the overlap's weight `W_ab = Σ_v s_va s_vb` and its centre, the pivot `c_ab` (the
//! `s_va s_vb`-weighted mean rest vertex). The blended error of the shared vertices,
//! `Σ_v s_va s_vb |L_a(v) − L_b(v)|²`, splits into a part fixed by the rotations and
//! `W_ab |L_a(c_ab) − L_b(c_ab)|²`, which the translations control. Projecting a frame keeps every
//! rotation and re-solves the translations that minimise the second part over all pairs, plus a pull
//! (`anchor`, per unit of handle mass) towards the model's own translations: it fixes the one free
//! motion the joints leave (the whole body's) at the model's, keeps handles that share nothing where they
//! were, and — at the default strength — keeps part of the motion that the network put into translations
//! rather than rotations. One K × K solve per frame.
//!
//! With a small anchor, where the pairs form a tree this is "translations follow from rotations, the root
//! free" exactly; where the weights overlap in loops, it is the least-squares compromise.

use glam::{DVec3, Mat3, Vec3};

use super::handle_motion::{HandleFrame, HandleMotion, HandleRig};

/// Pull towards the model's translations, relative to the joints (per unit of handle mass against per
/// unit of overlap). Chosen by measurement (`docs/EVAL.md`, 80 test windows and 28 characters): at 1e-3
/// the joints close almost exactly but the motion loses its text (R-Precision top-3 0.98 → 0.61, FID
/// 0.07 → 0.52: the network's rotations are too noisy to carry the motion alone); at 0.1 it keeps it
/// (0.97, FID 0.14) and still takes unseen tearing from 31 % to 14 %.
pub const DEFAULT_ANCHOR: f64 = 0.1;

/// The bend limit sampling uses unless told otherwise (`Articulation::with_limit`): 75°. Chosen by
/// measurement (`tapmo tearing --joint-limit off|90|75|60`, `docs/EVAL.md`, session 14) on 25 training
/// characters (animals, enemies, fish: torn median 1.6 → 0.9 %, worst 26.0 → 18.4 %) and the 7 bundled
/// ones (median 2.2 → 0.5 %; Casual's worst prompt 7.4 → 0.5 %, Adventurer's 6.0 → 0.7 %: the raised
/// hand no longer curls into a blade), the per-prompt checks as good or better; the cost, in the
/// evaluator's space: R-Precision top-3 0.953 → 0.844, FID 0.219 → 0.316 (any limit, even 120°, costs
/// as much). The training motions bend a joint further in 2.8–5.4 % of the joint-frames (`tapmo data
/// report`). 60° tears less still but slows runs, and cuts more of the real knees and elbows.
pub const DEFAULT_LIMIT: Option<f32> = Some(75.0 * std::f32::consts::PI / 180.0);

/// The bend limit of a humanoid's shoulders (`JointOptions::shoulder_limit`): none. Measured (`tapmo eval
/// --prompts-only --characters template-slim,template-s1,template-s7,template-s30 --shoulder-limit off`,
/// `docs/EVAL.md`, session 26): on the bodies the denoiser trained on, hands above the head 8 → 22 of 48
/// (held-out phrasings 7 → 19), walk, run and turn the same; real raise clips closed as the sampler
/// closes them keep 46 / 48 of 60 / 57 raises above the head instead of 37 / 43; on 31 characters torn
/// median 0.2 → 0.3 %, worst 3.6 % either way (the Casual 0.2 → 0.9 %). Those raises counted bodies that
/// fell: closed at every step, free shoulders laid 44 of 48 left-hand raises down, so a rig with free
/// shoulders is closed on the finished motion only (`diffusion::sample::Articulate::every_step_for`,
/// session 29): 23 | 20 of 48 above the head, none fallen.
pub const DEFAULT_SHOULDER_LIMIT: Option<Option<f32>> = Some(None);

/// The bend limit of a humanoid's elbows (the forearm under a shoulder, `JointOptions::elbow_limit`):
/// the joint limit's. A running arm bends 90–110° at the elbow, and held to 75° at every denoising
/// step the Knight's laid arms whirl into blades; but the rule finds elbows by slot, and on rigs whose
/// slots are other parts a free "elbow" let mech George tumble head over heels while raising a hand;
/// with the limbs laid, free elbows raised no more hands (`docs/EVAL.md`, session 27).
pub const DEFAULT_ELBOW_LIMIT: Option<Option<f32>> = None;

/// Where the sampler holds the bend limits by default: at every denoising step, as since session 14.
pub const DEFAULT_LIMITS_AT: LimitsAt = LimitsAt::EveryStep;

/// Where the sampler holds the bend limits, when it closes the joints at every denoising step
/// (`diffusion::sample::Articulate`; closed on the finished motion only, they hold there). On the
/// finished motion the limits always hold.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LimitsAt {
    /// At every denoising step and on the finished motion.
    EveryStep,
    /// On the finished motion only: the steps close the joints without them.
    Final,
    /// On the finished motion only where the rig's limbs are turned to the motion data's rest
    /// (`HandleRig::rest_turns`, laid limbs): held at every step there, a running arm's elbow fights the
    /// limit and the arm whirls into a blade (`docs/EVAL.md`, sessions 27–28); at every step elsewhere.
    FinalIfTurned,
}

impl LimitsAt {
    /// Whether the limits hold at the denoising steps of a rig with (`turned`) or without rest turns.
    pub fn at_steps(self, turned: bool) -> bool {
        match self {
            LimitsAt::EveryStep => true,
            LimitsAt::Final => false,
            LimitsAt::FinalIfTurned => !turned,
        }
    }
}

/// How hard a joint of the tree between bound pieces closes, in units of the anchor's pull on its lighter
/// handle ([`Articulation::with_floor`]): 100, nearly exact. Measured (`tapmo tearing --joint-floor 0|10|100`,
/// `docs/EVAL.md`, session 16) on the 21 unseen and 7 bundled characters: joints opened worst 24.3 → 8.6 →
/// 7.9 % (Stan 14.8 → 0.2, Enemy_2Legs 15.1 → 0.0), torn median 0.7 → 0.8 → 0.7 %, worst 11.9 % each,
/// bending kept (10.8 %). Applied to every joint of the tree instead, it tore the one-piece meshes (torn
/// median 0.7 → 1.7 %, every dinosaur worse).
pub const DEFAULT_FLOOR: f64 = 100.0;

/// A chain's handles are anchored this much of the anchor: enough to keep the solve well posed, not
/// enough to pull against the joints (see `project_frame`).
const CHAIN_ANCHOR: f64 = 1e-3;

/// An anchor that closes the joints almost exactly.
pub const HARD_ANCHOR: f64 = 1e-3;

/// Weights below this do not count as a share (the predictor's rows are dense, with long tiny tails).
const MIN_SHARE: f32 = 1e-3;

/// How the joints are closed: what sampling, the benchmark and the commands pass to
/// [`Articulation::configured`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointOptions {
    /// Pull towards the model's own translations ([`DEFAULT_ANCHOR`]).
    pub anchor: f64,
    pub closing: Closing,
    /// Most a handle may turn against its parent in the joint tree, radians
    /// ([`Articulation::limit_bends`]); `None`: no limit. A humanoid's shoulders take `shoulder_limit`,
    /// its elbows `elbow_limit`.
    pub limit: Option<f32>,
    /// The limit of a humanoid's shoulders instead ([`Articulation::with_shoulder_limit`],
    /// [`DEFAULT_SHOULDER_LIMIT`]): `None`, the same as `limit`; `Some(None)`, no limit there.
    pub shoulder_limit: Option<Option<f32>>,
    /// The limit of a humanoid's elbows instead ([`Articulation::with_elbow_limit`],
    /// [`DEFAULT_ELBOW_LIMIT`]): `None`, the same as `limit`; `Some(None)`, no limit there.
    pub elbow_limit: Option<Option<f32>>,
    /// Where the sampler holds the bend limits ([`LimitsAt`], [`DEFAULT_LIMITS_AT`]).
    pub limits_at: LimitsAt,
    /// Each joint of the joint tree between bound pieces pulls at least this many times as hard as the
    /// anchor does on its lighter handle ([`DEFAULT_FLOOR`], [`Articulation::with_floor`]); 0: by the
    /// overlap's own weight.
    pub floor: f64,
}

impl Default for JointOptions {
    fn default() -> Self {
        Self {
            anchor: DEFAULT_ANCHOR,
            closing: Closing::default(),
            limit: DEFAULT_LIMIT,
            shoulder_limit: DEFAULT_SHOULDER_LIMIT,
            elbow_limit: DEFAULT_ELBOW_LIMIT,
            limits_at: DEFAULT_LIMITS_AT,
            floor: DEFAULT_FLOOR,
        }
    }
}

/// Where two handles meet.
#[derive(Clone, Debug, PartialEq)]
pub struct Joint {
    pub a: usize,
    pub b: usize,
    /// `Σ_v s_va s_vb` over the shared vertices (in vertices).
    pub weight: f32,
    /// The overlap's centre in rest space.
    pub pivot: Vec3,
    /// Where bound pieces touch: the pivot is their contact ([`pivots_at_contacts`]).
    pub bound: bool,
}

/// The joints of one rig, ready to project many frames.
#[derive(Clone, Debug)]
pub struct Articulation {
    handles: Vec<Vec3>,
    joints: Vec<Joint>,
    /// Column sums of the weights (in vertices).
    mass: Vec<f64>,
    anchor: f64,
    closing: Closing,
    /// Most a handle may turn relative to its parent in the joint tree (radians); `None`: no limit.
    limit: Option<f32>,
    /// The handles held by `shoulder_limit` instead of `limit` (see [`Articulation::with_shoulder_limit`]).
    shoulders: Vec<usize>,
    shoulder_limit: Option<f32>,
    /// The forearms held by `elbow_limit` instead of `limit` (see [`Articulation::with_elbow_limit`]).
    elbows: Vec<usize>,
    elbow_limit: Option<f32>,
    /// Whether the sampler holds the limits at its denoising steps too ([`LimitsAt`]).
    step_limits: bool,
    /// See [`JointOptions::floor`].
    floor: f64,
    /// The strongest joints as a tree from handle 0 (maximum spanning tree of the overlaps): per handle,
    /// its parent and the pivot they share; handles in a tree order (parents first).
    parent: Vec<Option<(usize, Vec3)>>,
    order: Vec<usize>,
    /// The rig's chains: their turns are spread before the bends are limited.
    chains: Vec<super::chains::Chain>,
}

/// How much harder a skeleton's joint pulls than the anchor, per unit of its lighter handle's mass:
/// closed to a ten-thousandth of the gap the network left.
const SKELETON_PULL: f64 = 1e4;

/// Contacts are looked for within this share of the rest mesh's largest extent.
const CONTACT_RADIUS: f32 = 0.015;

/// Where the skin binds pieces to one handle each, two bound pieces meet where they touch, not at the
/// centre of their handles' blended overlap (which for diffuse weights lies anywhere between them): a
/// hand bound to its handle turns off its forearm about a pivot a hand's length away. Each joint with
/// bound vertices of one handle touching vertices of the other (nearest rest vertex of another handle
/// within [`CONTACT_RADIUS`]) gets the mean of those contacts as its pivot; its weight stays the blend's.
/// On 14 unseen characters made of pieces (2 s walks) this takes the median share of contacts that part
/// from 2.7 % to 1.8 % (1.0 % unbound), worst 38 → 25 %, tearing unchanged (`docs/EVAL.md`, session 12).
fn pivots_at_contacts(rest: &[Vec3], rig: &HandleRig, joints: &mut [Joint]) {
    let k = rig.handle_count();
    let n = rig.vertex_count().min(rest.len());
    let argmax = |row: &[f32]| {
        (0..k)
            .max_by(|&a, &b| row[a].total_cmp(&row[b]))
            .unwrap_or(0)
    };
    let label: Vec<u32> = (0..n).map(|v| argmax(rig.row(v)) as u32).collect();
    let bound: Vec<bool> = (0..n)
        .map(|v| rig.row(v)[label[v] as usize] >= 1.0 && rig.blend_row(v) != rig.row(v))
        .collect();
    // Every rig carries a blend now (the skin is smoothed): a mesh in one piece has nothing bound, and
    // the contact search over all its vertices would find nothing to keep — on every generation.
    if !bound.contains(&true) {
        return;
    }
    let (lo, hi) = rest[..n]
        .iter()
        .fold((Vec3::MAX, Vec3::MIN), |(a, b), p| (a.min(*p), b.max(*p)));
    let extent = (hi - lo).max_element();
    let contacts = super::metrics::Contacts::new(&rest[..n], &label, CONTACT_RADIUS * extent);
    let mut sum = vec![(DVec3::ZERO, 0usize); k * k];
    for &[v, u] in contacts.pairs() {
        let (v, u) = (v as usize, u as usize);
        if !(bound[v] || bound[u]) {
            continue;
        }
        let (a, b) = (
            label[v].min(label[u]) as usize,
            label[v].max(label[u]) as usize,
        );
        let s = &mut sum[a * k + b];
        s.0 += (rest[v] + rest[u]).as_dvec3() * 0.5;
        s.1 += 1;
    }
    for j in joints.iter_mut() {
        let (p, count) = sum[j.a * k + j.b];
        if count > 0 {
            j.pivot = (p / count as f64).as_vec3();
            j.bound = true;
        }
    }
}

/// How a frame's joints are closed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Closing {
    /// Keep the rotations, re-solve the translations (least squares over every joint, with the anchor).
    #[default]
    Translations,
    /// Down the joint tree, turn each handle about the pivot it shares with its parent so that its centre
    /// points where the network put it, at its rest distance from the pivot (a bone keeps its length),
    /// and take the translation that puts the pivot where the parent carries it: joints close exactly
    /// and motion the network put into translations becomes rotation. Twist stays the network's.
    Swing,
    /// As `Translations`, over the joint tree's joints only ([`Articulation::tree_only`]). Measured worse
    /// than all joints on unseen characters (torn median 17.0 % against 13.2 %, `docs/EVAL.md`).
    Tree,
}

impl Articulation {
    /// The joints of `rig` over its rest vertices `rest` (the rig's own space).
    pub fn new(rest: &[Vec3], rig: &HandleRig) -> Self {
        Self::with_min_share(rest, rig, MIN_SHARE)
    }

    /// The joints of `rig`, closed as `options` say.
    pub fn configured(rest: &[Vec3], rig: &HandleRig, options: &JointOptions) -> Self {
        Self::new(rest, rig)
            .with_anchor(options.anchor)
            .with_closing(options.closing)
            .with_limit(options.limit)
            .with_shoulder_limit(options.shoulder_limit)
            .with_elbow_limit(options.elbow_limit)
            .with_step_limits(options.limits_at.at_steps(!rig.rest_turns.is_empty()))
            .with_floor(options.floor)
    }

    /// As [`Articulation::new`], counting a vertex as shared by two handles only where both weigh more
    /// than `min_share`.
    pub fn with_min_share(rest: &[Vec3], rig: &HandleRig, min_share: f32) -> Self {
        let k = rig.handle_count();
        let mut weight = vec![0.0f64; k * k];
        let mut pivot = vec![DVec3::ZERO; k * k];
        let mut mass = vec![0.0f64; k];
        let mut share: Vec<(usize, f64)> = Vec::with_capacity(k);
        for (v, p) in rest.iter().enumerate().take(rig.vertex_count()) {
            share.clear();
            // The blend, not a skin that binds pieces rigidly: a mech's forearm plate and its upper
            // arm share no vertex, but their handles still meet at the elbow.
            for (h, &w) in rig.blend_row(v).iter().enumerate() {
                mass[h] += w as f64;
                if w > min_share {
                    share.push((h, w as f64));
                }
            }
            let p = p.as_dvec3();
            for (i, &(a, wa)) in share.iter().enumerate() {
                for &(b, wb) in &share[i + 1..] {
                    weight[a * k + b] += wa * wb;
                    pivot[a * k + b] += p * (wa * wb);
                }
            }
        }
        let mut joints = Vec::new();
        for a in 0..k {
            for b in a + 1..k {
                let w = weight[a * k + b];
                if w > 1e-9 {
                    joints.push(Joint {
                        a,
                        b,
                        weight: w as f32,
                        pivot: (pivot[a * k + b] / w).as_vec3(),
                        bound: false,
                    });
                }
            }
        }
        if rig.blend.is_some() {
            pivots_at_contacts(rest, rig, &mut joints);
        }
        let (parent, order) = spanning_tree(k, &joints);
        Self {
            handles: rig.handles.clone(),
            joints,
            mass,
            anchor: DEFAULT_ANCHOR,
            closing: Closing::default(),
            limit: None,
            shoulders: Vec::new(),
            shoulder_limit: None,
            elbows: Vec::new(),
            elbow_limit: None,
            step_limits: true,
            floor: 0.0,
            parent,
            order,
            chains: rig.chains.clone(),
        }
    }

    /// The joints of a rig that carries its character's own skin ([`HandleRig::skeleton_joints`]) over
    /// its rest vertices `rest`: each joint of the skeleton between two handles, closed hard at its bind
    /// position, so that the character's skeleton can follow the motion exactly; and where pieces of the
    /// skin touch across handles that the skeleton leaves apart (a body and legs hung side by side from
    /// an unskinned root, an IK foot), the joint of their contact, as hard, so that they stay together.
    /// Those only join what the skeleton's joints leave unconnected: no loop, so every joint closes. No
    /// bend limit, no chains: this closes a motion already closed and limited on the blend's joints.
    /// `None` for a rig without skeleton joints.
    pub fn at_skeleton(rest: &[Vec3], rig: &HandleRig, options: &JointOptions) -> Option<Self> {
        if rig.skeleton_joints.is_empty() {
            return None;
        }
        let k = rig.handle_count();
        let mut mass = vec![0.0f64; k];
        for v in 0..rig.vertex_count() {
            for (m, &w) in mass.iter_mut().zip(rig.row(v)) {
                *m += w as f64;
            }
        }
        let hard = |a: usize, b: usize| {
            (SKELETON_PULL * options.anchor.max(1e-6) * mass[a].min(mass[b]).max(1.0)) as f32
        };
        // Which handles are joined already (union–find over the joints taken).
        let mut group: Vec<usize> = (0..k).collect();
        fn find(group: &mut [usize], mut h: usize) -> usize {
            while group[h] != h {
                group[h] = group[group[h]];
                h = group[h];
            }
            h
        }
        let mut joints: Vec<Joint> = Vec::new();
        for s in &rig.skeleton_joints {
            let (a, b) = (s.parent.min(s.child), s.parent.max(s.child));
            // One pivot per pair of handles: the first, nearest the root (parents come first).
            if a == b || b >= k || joints.iter().any(|j| (j.a, j.b) == (a, b)) {
                continue;
            }
            let (ga, gb) = (find(&mut group, a), find(&mut group, b));
            group[ga] = gb;
            joints.push(Joint {
                a,
                b,
                weight: hard(a, b),
                pivot: s.pivot,
                bound: false,
            });
        }
        let mut contacts: Vec<Joint> = Self::new(rest, rig)
            .joints
            .into_iter()
            .filter(|j| j.bound)
            .collect();
        contacts.sort_by(|x, y| y.weight.total_cmp(&x.weight));
        for j in contacts {
            let (ga, gb) = (find(&mut group, j.a), find(&mut group, j.b));
            if ga != gb {
                group[ga] = gb;
                joints.push(Joint {
                    weight: hard(j.a, j.b),
                    ..j
                });
            }
        }
        let (parent, order) = spanning_tree(k, &joints);
        Some(Self {
            handles: rig.handles.clone(),
            joints,
            mass,
            anchor: options.anchor.max(0.0),
            closing: Closing::Translations,
            limit: None,
            shoulders: Vec::new(),
            shoulder_limit: None,
            elbows: Vec::new(),
            elbow_limit: None,
            step_limits: true,
            floor: 0.0,
            parent,
            order,
            chains: Vec::new(),
        })
    }

    /// The same joints closed another way.
    pub fn with_closing(mut self, closing: Closing) -> Self {
        self.closing = closing;
        if closing == Closing::Tree {
            self = self.tree_only();
        }
        self
    }

    /// `frame` with its joints closed down the tree by swinging each handle (see [`Closing::Swing`]).
    pub fn swing_frame(&self, frame: &HandleFrame, fixed: &[bool]) -> HandleFrame {
        let mut out = frame.clone();
        let is_fixed = |h: usize| fixed.get(h).copied().unwrap_or(false);
        for &k in &self.order {
            let Some((q, pivot)) = self.parent[k] else {
                continue;
            };
            if is_fixed(k) {
                continue;
            }
            let h = self.handles[k];
            // Where the parent (already closed) carries the pivot, and where the network put the centre.
            let carried = out.local_rotation[q] * (pivot - self.handles[q])
                + self.handles[q]
                + out.local_translation[q];
            let target = h + frame.local_translation[k];
            let bone = frame.local_rotation[k] * (h - pivot);
            let aim = target - carried;
            let mut r = frame.local_rotation[k];
            // A chain's handles have no translation of the network's to aim at (see `project_frame`).
            if !self.in_chain(k) && bone.length() > 1e-4 && aim.length() > 1e-4 {
                let swing = glam::Quat::from_rotation_arc(bone.normalize(), aim.normalize());
                r = Mat3::from_quat(swing) * r;
            }
            // The swing may bend further than the network did: held to the limit against the parent.
            if let Some(limit) = self.limit_of(k) {
                let parent = out.local_rotation[q];
                r = parent * Mat3::from_quat(clamp_turn(parent.transpose() * r, limit));
            }
            out.local_rotation[k] = r;
            // L_k(pivot) = carried.
            out.local_translation[k] = carried - r * (pivot - h) - h;
        }
        out
    }

    fn in_chain(&self, h: usize) -> bool {
        self.chains.iter().any(|c| c.handles.contains(&h))
    }

    /// The same joints with another pull towards the model's translations (see [`DEFAULT_ANCHOR`]).
    pub fn with_anchor(mut self, anchor: f64) -> Self {
        self.anchor = anchor.max(0.0);
        self
    }

    /// The same joints, with each joint of the tree between bound pieces ([`Joint::bound`]) pulling at
    /// least `floor` × the anchor's pull on its lighter handle: where the skin binds pieces whole, two
    /// handles share only the blend's thin seam, the anchor outweighs it, and the piece keeps the
    /// network's translation and floats off its neighbour. Joints within one piece keep their overlap's
    /// weight: there a hard closing tears the diffuse blend.
    pub fn with_floor(mut self, floor: f64) -> Self {
        self.floor = if floor.is_finite() {
            floor.max(0.0)
        } else {
            0.0
        };
        self
    }

    /// The pull with which `j` closes: its overlap, or the floor where it is a joint of the tree
    /// between bound pieces.
    fn pull(&self, j: &Joint) -> f64 {
        let w = j.weight as f64;
        let in_tree = self.parent[j.b].is_some_and(|(p, _)| p == j.a)
            || self.parent[j.a].is_some_and(|(p, _)| p == j.b);
        if self.floor > 0.0 && in_tree && j.bound {
            let lighter = self.mass[j.a].min(self.mass[j.b]).max(1.0);
            w.max(self.floor * self.anchor * lighter)
        } else {
            w
        }
    }

    /// The same joints, with each handle's turn relative to its parent in the joint tree held to at most
    /// `limit` radians before the joints are closed (see [`Articulation::limit_bends`]); `None` or a
    /// non-finite or negative value: no limit.
    pub fn with_limit(mut self, limit: Option<f32>) -> Self {
        self.limit = valid_limit(limit);
        self
    }

    /// The same joints with the upper arms of a humanoid's joint tree held to `limit` instead
    /// (`None`: the bend limit of the other joints; `Some(None)`: no limit at the shoulders). An arm
    /// raised above the head turns some 130° from the data's rest against the chest, past the limit
    /// that keeps knees and other joints from curling into blades (`docs/EVAL.md`, session 25). A
    /// shoulder is the upper arm of one of the tree's arms (`Articulation::arms`): on other rigs
    /// nothing changes.
    pub fn with_shoulder_limit(mut self, limit: Option<Option<f32>>) -> Self {
        let Some(limit) = limit else {
            self.shoulders.clear();
            return self;
        };
        self.shoulders = self.arms().into_iter().map(|(arm, _)| arm).collect();
        self.shoulder_limit = valid_limit(limit);
        self
    }

    /// The same joints with the forearms of a humanoid's arms (see [`Articulation::with_shoulder_limit`])
    /// held to `limit` against their upper arms instead (`None`: the bend limit of the other joints;
    /// `Some(None)`: no limit at the elbows; [`DEFAULT_ELBOW_LIMIT`]).
    pub fn with_elbow_limit(mut self, limit: Option<Option<f32>>) -> Self {
        let Some(limit) = limit else {
            self.elbows.clear();
            return self;
        };
        self.elbows = self.arms().into_iter().map(|(_, fore)| fore).collect();
        self.elbow_limit = valid_limit(limit);
        self
    }

    /// A humanoid's arms in the joint tree, `(upper arm, forearm)`: an upper-arm slot (5, 8) whose tree
    /// parent is the spine, chest or neck and whose child is its forearm, neither of them in a chain. On
    /// other rigs those handle indices are other parts, and none is found.
    fn arms(&self) -> Vec<(usize, usize)> {
        use crate::rig::semantics::SLOT_NAMES;
        let slot = |name: &str| SLOT_NAMES.iter().position(|s| *s == name);
        let torso = [slot("spine"), slot("chest"), slot("neck")];
        [("upper_arm.L", "forearm.L"), ("upper_arm.R", "forearm.R")]
            .into_iter()
            .filter_map(|(arm, fore)| {
                let (arm, fore) = (slot(arm)?, slot(fore)?);
                let parent = self.parent.get(arm).copied().flatten()?.0;
                let fore_parent = self.parent.get(fore).copied().flatten()?.0;
                // A chain handed an unused arm slot (a long neck) is no arm.
                let arm_like = !self.in_chain(arm) && !self.in_chain(fore);
                (arm_like && torso.contains(&Some(parent)) && fore_parent == arm)
                    .then_some((arm, fore))
            })
            .collect()
    }

    /// The bend limit of handle `k` against its tree parent.
    fn limit_of(&self, k: usize) -> Option<f32> {
        if self.shoulders.contains(&k) {
            self.shoulder_limit
        } else if self.elbows.contains(&k) {
            self.elbow_limit
        } else {
            self.limit
        }
    }

    /// The same joints with no bend limit anywhere, the shoulders' and elbows' included.
    pub fn without_limits(self) -> Self {
        self.with_limit(None)
            .with_shoulder_limit(Some(None))
            .with_elbow_limit(Some(None))
    }

    /// Whether any handle's bend is limited.
    fn limits_any(&self) -> bool {
        self.limit.is_some()
            || (!self.shoulders.is_empty() && self.shoulder_limit.is_some())
            || (!self.elbows.is_empty() && self.elbow_limit.is_some())
    }

    /// Whether a humanoid's shoulders turn further than the other joints may: shoulders found, and a
    /// shoulder limit looser than the joint limit (or none where the others have one).
    pub fn frees_shoulders(&self) -> bool {
        !self.shoulders.is_empty()
            && match (self.shoulder_limit, self.limit) {
                (None, Some(_)) => true,
                (Some(s), Some(l)) => s > l,
                (_, None) => false,
            }
    }

    /// The upper arms held by the shoulder limit (see [`Articulation::with_shoulder_limit`]).
    pub fn shoulders(&self) -> &[usize] {
        &self.shoulders
    }

    /// The same joints with the limits held (`true`) or not at the sampler's denoising steps
    /// ([`LimitsAt`]); the finished motion's closing holds them either way.
    pub fn with_step_limits(mut self, hold: bool) -> Self {
        self.step_limits = hold;
        self
    }

    /// The closing for the sampler's denoising steps: these joints, without their limits where
    /// [`Articulation::with_step_limits`] says so; `None` when it is these joints as they are.
    pub fn step_closing(&self) -> Option<Self> {
        (!self.step_limits && self.limits_any()).then(|| self.clone().without_limits())
    }

    /// The forearms held by the elbow limit (see [`Articulation::with_elbow_limit`]).
    pub fn elbows(&self) -> &[usize] {
        &self.elbows
    }

    /// Every bend of every frame of `motion` in degrees, with the weight of its joint (`Joint::weight`,
    /// the vertices the two handles share: a handle that holds almost nothing may spin freely). Feed
    /// [`weighted_quantile`].
    pub fn weighted_bends(&self, motion: &HandleMotion) -> Vec<(f32, f32)> {
        self.weighted(motion, |frame| self.bends(frame))
    }

    /// Every twist of every frame of `motion` in degrees ([`Articulation::twists`]), weighted as
    /// [`Articulation::weighted_bends`] weighs bends.
    pub fn weighted_twists(&self, motion: &HandleMotion) -> Vec<(f32, f32)> {
        self.weighted(motion, |frame| self.twists(frame))
    }

    /// Per frame of `motion`, each handle's angle (`per_frame`, radians) in degrees, with the weight of
    /// the joint to its parent in the tree.
    fn weighted(
        &self,
        motion: &HandleMotion,
        per_frame: impl Fn(&HandleFrame) -> Vec<Option<f32>>,
    ) -> Vec<(f32, f32)> {
        let weight: Vec<f32> = (0..self.handles.len())
            .map(|k| {
                self.parent[k]
                    .and_then(|(q, _)| {
                        let (a, b) = (q.min(k), q.max(k));
                        self.joints.iter().find(|j| (j.a, j.b) == (a, b))
                    })
                    .map_or(0.0, |j| j.weight)
            })
            .collect();
        (0..motion.frame_count())
            .flat_map(|f| {
                per_frame(&motion.frame(f))
                    .into_iter()
                    .zip(&weight)
                    .filter_map(|(a, &w)| a.map(|a| (a.to_degrees(), w)))
                    .collect::<Vec<_>>()
            })
            .collect()
    }

    /// Per handle, how far (radians, 0–π) its rotation against its parent's in the joint tree turns
    /// about its own bone — the line from the joint's pivot to the handle's rest centre — (the twist of
    /// a swing–twist split; `None` without a parent or a bone). Linear blending collapses a limb
    /// twisted far against its neighbour into a flat ribbon where the two meet.
    pub fn twists(&self, frame: &HandleFrame) -> Vec<Option<f32>> {
        (0..self.handles.len())
            .map(|k| {
                let (q, pivot) = self.parent[k]?;
                let bone = (self.handles[k] - pivot).try_normalize()?;
                let r = glam::Quat::from_mat3(
                    &(frame.local_rotation[q].transpose() * frame.local_rotation[k]),
                )
                .normalize();
                let along = bone * r.xyz().dot(bone);
                let twist = glam::Quat::from_xyzw(along.x, along.y, along.z, r.w);
                if twist.length_squared() < 1e-12 {
                    // A half turn about an axis across the bone: no twist.
                    return Some(0.0);
                }
                Some(twist.normalize().angle_between(glam::Quat::IDENTITY))
            })
            .collect()
    }

    /// Per handle, the angle in radians between its rotation and its parent's in the joint tree (`None`
    /// for handles without a parent): how far the joint between them bends.
    pub fn bends(&self, frame: &HandleFrame) -> Vec<Option<f32>> {
        (0..self.handles.len())
            .map(|k| {
                let (q, _) = self.parent[k]?;
                Some(turn_angle(
                    frame.local_rotation[q].transpose() * frame.local_rotation[k],
                ))
            })
            .collect()
    }

    /// Down the joint tree, every bend beyond the limit is turned back to it (slerp of the relative
    /// rotation towards none), and the handles below follow with their own bends kept. Handles with
    /// `fixed[k]` keep their rotation. Whether any rotation changed.
    ///
    /// Why a limit: where a character tears, the network turns neighbouring handles far further apart
    /// than real motion through the same rig (`tapmo tearing`, bends: the Manta ray 165° against its
    /// own clip's 77°, a raised hand 120°+ off its forearm, curling into a blade), and no translation
    /// closes a joint bent that far on blended weights.
    pub fn limit_bends(&self, frame: &mut HandleFrame, fixed: &[bool]) -> bool {
        if !self.limits_any() {
            return false;
        }
        let is_fixed = |h: usize| fixed.get(h).copied().unwrap_or(false);
        let original = frame.local_rotation.clone();
        let mut changed = false;
        for &k in &self.order {
            let Some((q, _)) = self.parent[k] else {
                continue;
            };
            if is_fixed(k) {
                continue;
            }
            let relative = original[q].transpose() * original[k];
            let limit = self.limit_of(k).unwrap_or(f32::INFINITY);
            let beyond = turn_angle(relative) > limit;
            let turned = frame.local_rotation[q] * Mat3::from_quat(clamp_turn(relative, limit));
            if beyond || frame.local_rotation[q] != original[q] {
                frame.local_rotation[k] = turned;
                changed = true;
            }
        }
        changed
    }

    /// Only the joints of the tree are closed: each handle meets its parent, and the weak overlaps that
    /// close loops (a hanging hand that touches the thigh, one leg the other) no longer pin limbs together.
    pub fn tree_only(mut self) -> Self {
        let tree = &self.parent;
        self.joints.retain(|j| {
            tree[j.b].is_some_and(|(p, _)| p == j.a) || tree[j.a].is_some_and(|(p, _)| p == j.b)
        });
        self
    }

    /// The joint tree: per handle, its parent and the pivot they share (`None` for handle 0 and for
    /// handles no joint reaches).
    pub fn tree(&self) -> Vec<Option<(usize, Vec3)>> {
        self.parent.clone()
    }

    pub fn joints(&self) -> &[Joint] {
        &self.joints
    }

    /// How far apart the two sides of the joints land: the overlap-weighted RMS distance between
    /// `L_a(c_ab)` and `L_b(c_ab)`, in the rig's units.
    pub fn gap(&self, frame: &HandleFrame) -> f32 {
        let (mut sum, mut total) = (0.0f64, 0.0f64);
        for j in &self.joints {
            let d = self.local(frame, j.a, j.pivot) - self.local(frame, j.b, j.pivot);
            sum += j.weight as f64 * d.length_squared() as f64;
            total += j.weight as f64;
        }
        if total > 0.0 {
            (sum / total).sqrt() as f32
        } else {
            0.0
        }
    }

    /// `L_k(x) = R_k (x − h_k) + h_k + τ_k`.
    fn local(&self, frame: &HandleFrame, k: usize, x: Vec3) -> Vec3 {
        let h = self.handles[k];
        frame.local_rotation[k] * (x - h) + h + frame.local_translation[k]
    }

    /// `frame` with its local translations re-solved so that the joints close; handles with
    /// `fixed[k]` (locked ones) keep theirs and the others fit around them. Rotations and the global
    /// transform are untouched.
    pub fn project_frame(&self, frame: &HandleFrame, fixed: &[bool]) -> HandleFrame {
        let k = self.handles.len();
        let is_fixed = |h: usize| fixed.get(h).copied().unwrap_or(false);
        // Normal equations over the free handles: (L + λM) τ = Σ W (u_b − u_a) + λ M τ⁰.
        let free: Vec<usize> = (0..k).filter(|&h| !is_fixed(h)).collect();
        if free.is_empty() {
            return frame.clone();
        }
        let mut index = vec![usize::MAX; k];
        for (i, &h) in free.iter().enumerate() {
            index[h] = i;
        }
        let n = free.len();
        let mut a = vec![0.0f64; n * n];
        let mut rhs = vec![DVec3::ZERO; n];
        for (i, &h) in free.iter().enumerate() {
            // A chain's handles: the network's translations were made for one handle where the chain
            // now has several (and for unused ones before), so the joints place them, barely anchored.
            let share = if self.in_chain(h) { CHAIN_ANCHOR } else { 1.0 };
            let m = share * self.anchor * self.mass[h].max(1.0);
            a[i * n + i] += m;
            rhs[i] += frame.local_translation[h].as_dvec3() * m;
        }
        let rotated = |h: usize, x: Vec3| {
            let c = self.handles[h];
            (frame.local_rotation[h] * (x - c) + c).as_dvec3()
        };
        for j in &self.joints {
            let w = self.pull(j);
            // Want u_a + τ_a = u_b + τ_b.
            let (ua, ub) = (rotated(j.a, j.pivot), rotated(j.b, j.pivot));
            let (ia, ib) = (index[j.a], index[j.b]);
            match (ia != usize::MAX, ib != usize::MAX) {
                (true, true) => {
                    a[ia * n + ia] += w;
                    a[ib * n + ib] += w;
                    a[ia * n + ib] -= w;
                    a[ib * n + ia] -= w;
                    rhs[ia] += (ub - ua) * w;
                    rhs[ib] += (ua - ub) * w;
                }
                (true, false) => {
                    a[ia * n + ia] += w;
                    rhs[ia] += (ub + frame.local_translation[j.b].as_dvec3() - ua) * w;
                }
                (false, true) => {
                    a[ib * n + ib] += w;
                    rhs[ib] += (ua + frame.local_translation[j.a].as_dvec3() - ub) * w;
                }
                (false, false) => {}
            }
        }
        let mut out = frame.clone();
        if let Some(t) = super::drive::solve_spd(&a, n, &rhs) {
            for (i, &h) in free.iter().enumerate() {
                out.local_translation[h] = t[i].as_vec3();
            }
        }
        out
    }

    /// Every frame of `motion` projected. `keep[f * stride + c]` (a sampler lock's mask) marks locked
    /// features: a handle whose translation is locked on a frame keeps it there.
    pub fn project(&self, motion: &HandleMotion, keep: Option<&[bool]>) -> HandleMotion {
        let k = motion.handle_count;
        let s = HandleMotion::stride(k);
        let mut out = HandleMotion::new(k, motion.fps);
        out.data.reserve(motion.data.len());
        let mut fixed = vec![false; k];
        for f in 0..motion.frame_count() {
            for (h, x) in fixed.iter_mut().enumerate() {
                *x = keep.is_some_and(|m| m.get(f * s + 3 * h).copied().unwrap_or(false));
            }
            let start = out.data.len();
            out.data.extend_from_slice(motion.frame_slice(f));
            let mut frame = motion.frame(f);
            let unlimited = (self.limits_any() || !self.chains.is_empty())
                .then(|| frame.local_rotation.clone());
            let spread = super::chains::spread_turns(&self.chains, &mut frame, &fixed, self.limit);
            if (self.limit_bends(&mut frame, &fixed) || spread)
                && let Some(unlimited) = unlimited
            {
                // Only the turned handles: the others keep their exact 6D values, as below.
                for h in (0..k).filter(|&h| frame.local_rotation[h] != unlimited[h]) {
                    out.data[start + 3 * k + 6 * h..start + 3 * k + 6 * h + 6]
                        .copy_from_slice(&super::rotation::rot6_from_mat3(frame.local_rotation[h]));
                }
            }
            match self.closing {
                Closing::Translations | Closing::Tree => {
                    // Only the translations change: copy them into the original row, so rotations and
                    // the global transform keep their exact values (no 6D → matrix → 6D round trip).
                    let projected = self.project_frame(&frame, &fixed);
                    for h in 0..k {
                        if !fixed[h] {
                            out.data[start + 3 * h..start + 3 * h + 3]
                                .copy_from_slice(&projected.local_translation[h].to_array());
                        }
                    }
                }
                Closing::Swing => {
                    let swung = self.swing_frame(&frame, &fixed);
                    for h in 0..k {
                        if !fixed[h] {
                            out.data[start + 3 * h..start + 3 * h + 3]
                                .copy_from_slice(&swung.local_translation[h].to_array());
                            out.data[start + 3 * k + 6 * h..start + 3 * k + 6 * h + 6]
                                .copy_from_slice(&super::rotation::rot6_from_mat3(
                                    swung.local_rotation[h],
                                ));
                        }
                    }
                }
            }
        }
        out
    }

    /// The mean of [`Articulation::gap`] over the frames of `motion`.
    pub fn mean_gap(&self, motion: &HandleMotion) -> f32 {
        let n = motion.frame_count();
        if n == 0 {
            return 0.0;
        }
        (0..n).map(|f| self.gap(&motion.frame(f))).sum::<f32>() / n as f32
    }
}

/// The angle of rotation `r` (radians, 0–π).
fn turn_angle(r: Mat3) -> f32 {
    glam::Quat::from_mat3(&r)
        .normalize()
        .angle_between(glam::Quat::IDENTITY)
}

/// A limit that is one: finite and not negative.
fn valid_limit(limit: Option<f32>) -> Option<f32> {
    limit.filter(|l| l.is_finite() && *l >= 0.0)
}

/// Rotation `r` turned back along its own axis to at most `limit` radians.
fn clamp_turn(r: Mat3, limit: f32) -> glam::Quat {
    let q = glam::Quat::from_mat3(&r).normalize();
    let angle = q.angle_between(glam::Quat::IDENTITY);
    if angle > limit {
        glam::Quat::IDENTITY.slerp(q, limit / angle)
    } else {
        q
    }
}

/// The value below which the share `q` of the total weight of `samples` (value, weight) lies; 0 when
/// they weigh nothing. Sorts `samples`.
pub fn weighted_quantile(samples: &mut [(f32, f32)], q: f32) -> f32 {
    let total: f32 = samples.iter().map(|s| s.1).sum();
    // NaN weights count as nothing.
    if total.is_nan() || total <= 0.0 {
        return 0.0;
    }
    samples.sort_by(|x, y| x.0.total_cmp(&y.0));
    let mut below = 0.0;
    for &(value, w) in samples.iter() {
        below += w;
        if below >= q * total {
            return value;
        }
    }
    samples.last().map_or(0.0, |s| s.0)
}

/// Maximum spanning tree of the joints from handle 0 (Prim): per handle its parent and their pivot, and
/// the handles in the order they join (parents first). Handles no joint reaches have no parent.
fn spanning_tree(k: usize, joints: &[Joint]) -> (Vec<Option<(usize, Vec3)>>, Vec<usize>) {
    let mut parent = vec![None; k];
    let mut order = Vec::with_capacity(k);
    let mut inside = vec![false; k];
    if k == 0 {
        return (parent, order);
    }
    inside[0] = true;
    order.push(0);
    loop {
        let best = joints
            .iter()
            .filter(|j| inside[j.a] != inside[j.b])
            .max_by(|x, y| x.weight.total_cmp(&y.weight));
        let Some(j) = best else { break };
        let (from, to) = if inside[j.a] { (j.a, j.b) } else { (j.b, j.a) };
        parent[to] = Some((from, j.pivot));
        inside[to] = true;
        order.push(to);
    }
    // Handles outside the tree keep their motion; list them so every handle is visited once.
    order.extend((0..k).filter(|&h| !inside[h]));
    (parent, order)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::drive;

    /// A bar along +X of 41 vertices, three handles blending smoothly: left, middle, right.
    fn bar() -> (Vec<Vec3>, HandleRig) {
        let rest: Vec<Vec3> = (0..41)
            .map(|i| Vec3::new(i as f32 * 0.05, 0.0, 0.0))
            .collect();
        let centres = [0.25f32, 1.0, 1.75];
        let mut weights = Vec::new();
        for p in &rest {
            let row: Vec<f32> = centres
                .iter()
                .map(|c| (-((p.x - c) / 0.3).powi(2)).exp())
                .collect();
            let s: f32 = row.iter().sum();
            weights.extend(row.iter().map(|w| w / s));
        }
        let handles = HandleRig::centroids(&rest, &weights, 3);
        let rig = HandleRig::skinned(vec!["a".into(), "b".into(), "c".into()], handles, weights);
        (rest, rig)
    }

    fn stretch(rest: &[Vec3], posed: &[Vec3]) -> f32 {
        rest.windows(2)
            .zip(posed.windows(2))
            .map(|(r, p)| ((p[1] - p[0]).length() / (r[1] - r[0]).length() - 1.0).abs())
            .fold(0.0, f32::max)
    }

    #[test]
    fn the_tree_closing_drops_the_weak_joint_that_closes_a_loop_and_closes_the_rest_exactly() {
        let (rest, rig) = bar();
        let all = Articulation::new(&rest, &rig);
        let pairs = |a: &Articulation| a.joints().iter().map(|j| (j.a, j.b)).collect::<Vec<_>>();
        assert!(pairs(&all).contains(&(0, 2)), "the ends overlap a little");
        let tree = all
            .clone()
            .with_closing(Closing::Tree)
            .with_anchor(HARD_ANCHOR);
        assert_eq!(pairs(&tree), vec![(0, 1), (1, 2)]);
        let mut f = HandleFrame::rest(3);
        f.local_rotation[2] = Mat3::from_rotation_z(0.8);
        f.local_translation[2] = Vec3::new(0.3, 0.4, 0.0);
        f.local_rotation[1] = Mat3::from_rotation_z(-0.3);
        let closed = tree.project_frame(&f, &[]);
        assert!(
            tree.gap(&closed) < 0.02 * tree.gap(&f),
            "{} vs {}",
            tree.gap(&closed),
            tree.gap(&f)
        );
    }

    #[test]
    fn detached_handles_are_pulled_back_to_their_joints() {
        let (rest, rig) = bar();
        let art = Articulation::new(&rest, &rig).with_anchor(HARD_ANCHOR);
        assert!(art.joints().iter().any(|j| (j.a, j.b) == (0, 1)));
        // The right handle bends 60° about the middle one's end and is also thrown 0.4 away.
        let mut frame = HandleFrame::rest(3);
        frame.local_rotation[2] = Mat3::from_rotation_z(1.0);
        frame.local_translation[2] = Vec3::new(0.4, -0.3, 0.0);
        let before = art.gap(&frame);
        let fixed = art.project_frame(&frame, &[false; 3]);
        let after = art.gap(&fixed);
        assert!(before > 0.2, "{before}");
        assert!(after < 0.02 * before, "gap {before} → {after}");
        // The mesh itself no longer tears apart between the handles.
        let torn = stretch(&rest, &drive(&rest, &rig, &frame));
        let mended = stretch(&rest, &drive(&rest, &rig, &fixed));
        assert!(mended < 0.5 * torn, "worst stretch {torn} → {mended}");
        // Rotations are kept.
        assert_eq!(fixed.local_rotation, frame.local_rotation);
    }

    #[test]
    fn the_default_anchor_closes_most_of_a_gap_but_keeps_some_of_the_motion() {
        let (rest, rig) = bar();
        let soft = Articulation::new(&rest, &rig);
        let hard = Articulation::new(&rest, &rig).with_anchor(HARD_ANCHOR);
        let mut frame = HandleFrame::rest(3);
        frame.local_translation[2] = Vec3::new(0.4, -0.3, 0.0);
        let (open, s, h) = (
            soft.gap(&frame),
            soft.gap(&soft.project_frame(&frame, &[false; 3])),
            hard.gap(&hard.project_frame(&frame, &[false; 3])),
        );
        assert!(h < s && s < 0.5 * open, "open {open}, soft {s}, hard {h}");
    }

    #[test]
    fn a_swing_turns_a_thrown_handle_into_a_rotation_about_its_joint() {
        let (rest, rig) = bar();
        let art = Articulation::new(&rest, &rig).with_closing(Closing::Swing);
        // The right handle is thrown up (a translation, no rotation), as the network moves limbs.
        let mut frame = HandleFrame::rest(3);
        frame.local_translation[2] = Vec3::new(-0.2, 0.5, 0.0);
        let out = art.swing_frame(&frame, &[false; 3]);
        // The tree's joints close exactly; the weak 0–2 overlap outside the tree stays a little open.
        assert!(
            art.gap(&out) < 0.02 * art.gap(&frame),
            "{} → {}",
            art.gap(&frame),
            art.gap(&out)
        );
        let (q, pivot) = art.parent[2].expect("handle 2 hangs off the tree");
        assert_eq!(q, 1);
        let centre = rig.handles[2] + out.local_translation[2];
        let was = rig.handles[2] + frame.local_translation[2];
        // The bone keeps its length and points where the network put the centre.
        let carried = out.local_rotation[1] * (pivot - rig.handles[1])
            + rig.handles[1]
            + out.local_translation[1];
        assert!(((centre - carried).length() - (rig.handles[2] - pivot).length()).abs() < 1e-4);
        assert!(
            (centre - carried)
                .normalize()
                .dot((was - carried).normalize())
                > 0.999
        );
        assert!(out.local_rotation[2].x_axis.y > 0.3, "it turned up");
        // Through `project`, with the motion path.
        let mut m = HandleMotion::new(3, 20.0);
        m.push_frame(&frame);
        assert!(art.mean_gap(&art.project(&m, None)) < 0.02 * art.gap(&frame));
    }

    #[test]
    fn a_twist_is_the_turn_about_the_bone_and_a_bend_is_not_one() {
        let (rest, rig) = bar();
        let art = Articulation::new(&rest, &rig);
        let (q, pivot) = art.parent[2].expect("handle 2 hangs off the tree");
        assert_eq!(q, 1);
        // The bar runs along +X, so handle 2's bone does too.
        let bone = (rig.handles[2] - pivot).normalize();
        assert!(bone.x > 0.99);
        let turned = |r: Mat3| {
            let mut frame = HandleFrame::rest(3);
            frame.local_rotation[2] = r;
            art.twists(&frame)[2].expect("a bone")
        };
        // 50° about the bone is all twist, 50° across it none; a swing and a twist together keep the
        // twist's share.
        assert!(
            (turned(Mat3::from_rotation_x(50f32.to_radians())).to_degrees() - 50.0).abs() < 0.01
        );
        assert!(turned(Mat3::from_rotation_z(50f32.to_radians())) < 1e-4);
        let both =
            Mat3::from_rotation_z(40f32.to_radians()) * Mat3::from_rotation_x(30f32.to_radians());
        assert!((turned(both).to_degrees() - 30.0).abs() < 0.01);
        // Relative to the parent: both turned alike, nothing twists.
        let mut frame = HandleFrame::rest(3);
        frame.local_rotation[1] = Mat3::from_rotation_x(1.0);
        frame.local_rotation[2] = Mat3::from_rotation_x(1.0);
        assert!(art.twists(&frame)[2].expect("a bone") < 1e-4);
        assert_eq!(art.twists(&frame)[0], None, "the root has no parent");
        // Weighted like the bends: one sample per joint and frame.
        let mut m = HandleMotion::new(3, 20.0);
        m.push_frame(&frame);
        m.push_frame(&HandleFrame::rest(3));
        assert_eq!(art.weighted_twists(&m).len(), art.weighted_bends(&m).len());
    }

    /// A column of seven handles in bands down Y, band `i` held by handle `order[i]`.
    fn column(order: [usize; 7]) -> (Vec<Vec3>, HandleRig) {
        let rest: Vec<Vec3> = (0..70)
            .map(|i| Vec3::new((i % 2) as f32 * 0.02, -(i as f32) / 70.0, 0.0))
            .collect();
        let banded = HandleRig::banded(&rest, 7, 6.0);
        let mut rig = banded.clone();
        for (band, &h) in order.iter().enumerate() {
            rig.handles[h] = banded.handles[band];
            for v in 0..rest.len() {
                rig.weights[v * 7 + h] = banded.weights[v * 7 + band];
            }
        }
        (rest, rig)
    }

    #[test]
    fn a_shoulder_under_the_chest_takes_its_own_limit_and_other_rigs_keep_one() {
        // Hips, spine, chest, then the left upper arm (slot 5) and forearm (6), then neck and head.
        let (rest, rig) = column([0, 1, 2, 5, 6, 3, 4]);
        let art = Articulation::new(&rest, &rig)
            .with_limit(Some(1.0))
            .with_shoulder_limit(Some(None));
        assert_eq!(art.parent[5].map(|p| p.0), Some(2));
        assert_eq!(art.shoulders(), &[5]);
        let mut frame = HandleFrame::rest(7);
        // The arm raised 2.2 rad against the chest, the forearm 1.6 rad further.
        frame.local_rotation[5] = Mat3::from_rotation_z(2.2);
        frame.local_rotation[6] = Mat3::from_rotation_z(3.8);
        let mut limited = frame.clone();
        art.limit_bends(&mut limited, &[]);
        let bends: Vec<f32> = art
            .bends(&limited)
            .iter()
            .map(|b| b.unwrap_or(0.0))
            .collect();
        assert!(
            (bends[5] - 2.2).abs() < 1e-4,
            "the shoulder is free: {bends:?}"
        );
        assert!(
            (bends[6] - 1.0).abs() < 1e-4,
            "the elbow keeps the limit: {bends:?}"
        );
        // A shoulder limit of its own; unset, the shoulder is held as any joint.
        let own = Articulation::new(&rest, &rig)
            .with_limit(Some(1.0))
            .with_shoulder_limit(Some(Some(1.5)));
        let mut held = frame.clone();
        own.limit_bends(&mut held, &[]);
        assert!((own.bends(&held)[5].unwrap_or(0.0) - 1.5).abs() < 1e-4);
        // Without limits (the closings after a rig's rest turns): nothing is held, shoulders included.
        let mut free = frame.clone();
        assert!(!own.clone().without_limits().limit_bends(&mut free, &[]));
        assert_eq!(free, frame);
        let unset = Articulation::new(&rest, &rig)
            .with_limit(Some(1.0))
            .with_shoulder_limit(None);
        assert!(unset.shoulders().is_empty());
        // Which of these free the shoulders (the sampler's `Auto` closes them at the end only): free,
        // or looser than the joint limit; not held as tight, not unset, not on a rig without limits.
        assert!(art.frees_shoulders() && own.frees_shoulders());
        assert!(!unset.frees_shoulders());
        let tight = Articulation::new(&rest, &rig)
            .with_limit(Some(1.0))
            .with_shoulder_limit(Some(Some(0.8)));
        assert_eq!(tight.shoulders(), &[5]);
        assert!(!tight.frees_shoulders());
        assert!(!art.clone().without_limits().frees_shoulders());
        // Slot 5 under the head (a plain column, handles in order): not a shoulder.
        let (rest, rig) = column([0, 1, 2, 3, 4, 5, 6]);
        let other = Articulation::new(&rest, &rig).with_shoulder_limit(Some(None));
        assert_eq!(other.parent[5].map(|p| p.0), Some(4));
        assert!(other.shoulders().is_empty());
        assert!(
            Articulation::new(&rest, &rig)
                .with_elbow_limit(Some(None))
                .elbows()
                .is_empty()
        );
    }

    #[test]
    fn the_steps_close_without_limits_only_where_limits_at_says() {
        let (rest, mut rig) = column([0, 1, 2, 5, 6, 3, 4]);
        let options = |limits_at| JointOptions {
            limit: Some(1.0),
            limits_at,
            ..Default::default()
        };
        let steps =
            |rig: &HandleRig, at| Articulation::configured(&rest, rig, &options(at)).step_closing();
        assert!(steps(&rig, LimitsAt::EveryStep).is_none());
        assert!(
            steps(&rig, LimitsAt::FinalIfTurned).is_none(),
            "no rest turns"
        );
        let free = steps(&rig, LimitsAt::Final).expect("the steps close without limits");
        // The spine bent 2.5 rad: the steps' closing leaves it, the finished motion's holds it to 1 rad.
        let mut frame = HandleFrame::rest(7);
        frame.local_rotation[1] = Mat3::from_rotation_x(2.5);
        assert!(!free.limit_bends(&mut frame.clone(), &[]));
        let finished = Articulation::configured(&rest, &rig, &options(LimitsAt::Final));
        assert!(finished.limit_bends(&mut frame.clone(), &[]));
        rig.rest_turns.push(crate::motion::RestTurn {
            handle: 5,
            turn: Mat3::from_rotation_z(0.6),
            pivot: rest[30],
        });
        assert!(
            steps(&rig, LimitsAt::FinalIfTurned).is_some(),
            "turned arms"
        );
        assert!(steps(&rig, LimitsAt::EveryStep).is_none());
        // Nothing to lift: a closing without limits is its own step closing.
        let unlimited = JointOptions {
            limit: None,
            shoulder_limit: Some(None),
            limits_at: LimitsAt::Final,
            ..Default::default()
        };
        assert!(
            Articulation::configured(&rest, &rig, &unlimited)
                .step_closing()
                .is_none()
        );
    }

    #[test]
    fn an_elbow_below_a_shoulder_takes_its_own_limit() {
        let (rest, rig) = column([0, 1, 2, 5, 6, 3, 4]);
        let art = Articulation::new(&rest, &rig)
            .with_limit(Some(1.0))
            .with_shoulder_limit(Some(None))
            .with_elbow_limit(Some(Some(2.0)));
        assert_eq!(art.elbows(), &[6]);
        // A runner's arm: the upper arm 0.8 rad forward, the forearm bent 1.7 rad further.
        let mut frame = HandleFrame::rest(7);
        frame.local_rotation[5] = Mat3::from_rotation_x(0.8);
        frame.local_rotation[6] = Mat3::from_rotation_x(2.5);
        // The neck and head of this column hang under the forearm: they follow it.
        frame.local_rotation[3] = Mat3::from_rotation_x(2.5);
        frame.local_rotation[4] = Mat3::from_rotation_x(2.5);
        let mut limited = frame.clone();
        assert!(
            !art.limit_bends(&mut limited, &[]),
            "within the elbow's 2 rad"
        );
        assert_eq!(limited, frame);
        // Bent past it, the forearm comes back to 2 rad and the upper arm stays where it was.
        frame.local_rotation[6] = Mat3::from_rotation_x(3.0);
        let mut limited = frame.clone();
        assert!(art.limit_bends(&mut limited, &[]));
        let bends = art.bends(&limited);
        assert!((bends[6].unwrap_or(0.0) - 2.0).abs() < 1e-4, "{bends:?}");
        assert_eq!(limited.local_rotation[5], frame.local_rotation[5]);
        // Unset, the elbow is held as any joint; without limits, not at all.
        let plain = Articulation::new(&rest, &rig)
            .with_limit(Some(1.0))
            .with_elbow_limit(None);
        assert!(plain.elbows().is_empty());
        let mut held = frame.clone();
        plain.limit_bends(&mut held, &[]);
        assert!((plain.bends(&held)[6].unwrap_or(0.0) - 1.0).abs() < 1e-4);
        let mut free = frame.clone();
        assert!(!art.without_limits().limit_bends(&mut free, &[]));
    }

    #[test]
    fn a_bend_beyond_the_limit_is_turned_back_and_the_handles_below_follow() {
        let (rest, rig) = bar();
        let art = Articulation::new(&rest, &rig).with_limit(Some(1.0));
        assert_eq!(art.parent[1].map(|p| p.0), Some(0));
        assert_eq!(art.parent[2].map(|p| p.0), Some(1));
        // The middle handle folds 1.6 rad off the left one; the right one bends 0.3 further.
        let mut frame = HandleFrame::rest(3);
        frame.local_rotation[1] = Mat3::from_rotation_z(1.6);
        frame.local_rotation[2] = Mat3::from_rotation_z(1.9);
        let bent = |f: &HandleFrame| {
            art.bends(f)
                .iter()
                .map(|b| b.unwrap_or(0.0))
                .collect::<Vec<_>>()
        };
        let before = bent(&frame);
        assert!(
            (before[1] - 1.6).abs() < 1e-4 && (before[2] - 0.3).abs() < 1e-4,
            "{before:?}"
        );
        let mut limited = frame.clone();
        assert!(art.limit_bends(&mut limited, &[]));
        let after = bent(&limited);
        assert!(
            (after[1] - 1.0).abs() < 1e-4,
            "held to the limit: {after:?}"
        );
        assert!(
            (after[2] - 0.3).abs() < 1e-4,
            "its own bend kept: {after:?}"
        );
        assert_eq!(limited.local_rotation[0], Mat3::IDENTITY);
        // Within the limit nothing changes, bit for bit.
        let mut small = HandleFrame::rest(3);
        small.local_rotation[2] = Mat3::from_rotation_z(0.9);
        let kept = small.clone();
        assert!(!art.limit_bends(&mut small, &[]));
        assert_eq!(small, kept);
        // A locked handle keeps its rotation; the one below it is held against it.
        let mut locked = frame.clone();
        art.limit_bends(&mut locked, &[false, true, false]);
        assert_eq!(locked.local_rotation[1], frame.local_rotation[1]);
        // Through `project`: the rotations written back, the joints then closed.
        let mut m = HandleMotion::new(3, 20.0);
        m.push_frame(&frame);
        let p = art.project(&m, None);
        assert!((bent(&p.frame(0))[1] - 1.0).abs() < 1e-3);
        // The root, not turned, keeps its 6D values exactly.
        assert_eq!(p.frame_slice(0)[9..15], m.frame_slice(0)[9..15]);
        // Without a limit the rotations are kept.
        let free = Articulation::new(&rest, &rig).project(&m, None);
        assert_eq!(free.frame(0).local_rotation, m.frame(0).local_rotation);
    }

    #[test]
    fn a_rigid_motion_is_left_alone() {
        let (rest, rig) = bar();
        let art = Articulation::new(&rest, &rig).with_anchor(HARD_ANCHOR);
        // One rotation for all, with the translations a rigid motion needs: nothing to mend.
        let r = Mat3::from_rotation_y(0.7) * Mat3::from_rotation_z(0.3);
        let shift = Vec3::new(0.1, 0.2, -0.3);
        let mut frame = HandleFrame::rest(3);
        for h in 0..3 {
            frame.local_rotation[h] = r;
            // R (x − h) + h + τ = R x + shift  ⇒  τ = R h − h + shift.
            frame.local_translation[h] = r * rig.handles[h] - rig.handles[h] + shift;
        }
        assert!(art.gap(&frame) < 1e-5);
        let out = art.project_frame(&frame, &[false; 3]);
        for h in 0..3 {
            let d = (out.local_translation[h] - frame.local_translation[h]).length();
            assert!(d < 1e-4, "handle {h} moved {d}");
        }
    }

    #[test]
    fn fixed_handles_keep_their_translation_and_the_others_fit_around_them() {
        let (rest, rig) = bar();
        let art = Articulation::new(&rest, &rig).with_anchor(HARD_ANCHOR);
        let mut frame = HandleFrame::rest(3);
        frame.local_translation[0] = Vec3::new(0.0, 0.5, 0.0);
        frame.local_rotation[1] = Mat3::from_rotation_z(0.5);
        let out = art.project_frame(&frame, &[true, false, false]);
        assert_eq!(out.local_translation[0], frame.local_translation[0]);
        // The middle handle follows the locked left one up.
        assert!(
            out.local_translation[1].y > 0.3,
            "{}",
            out.local_translation[1]
        );
        assert!(art.gap(&out) < 0.05 * art.gap(&frame));
        // The whole motion path: a mask that locks handle 0's translation on frame 0 only.
        let mut m = HandleMotion::new(3, 20.0);
        m.push_frame(&frame);
        m.push_frame(&frame);
        let s = HandleMotion::stride(3);
        let mut keep = vec![false; 2 * s];
        keep[0..3].fill(true);
        let p = art.project(&m, Some(&keep));
        assert_eq!(p.frame(0).local_translation[0], frame.local_translation[0]);
        assert_ne!(p.frame(1).local_translation[0], frame.local_translation[0]);
        assert_eq!(p.frame_slice(1)[9..], m.frame_slice(1)[9..]);
    }

    #[test]
    fn the_floor_holds_bound_pieces_together_and_leaves_a_blended_joint_alone() {
        // Two pieces, x in [0, 1] and [1.01, 2], each bound whole to its handle; the blend they came
        // from crosses over sharply at x = 1, so the handles share a thin seam.
        let rest: Vec<Vec3> = (0..=20)
            .map(|i| Vec3::X * (i as f32 * 0.05))
            .chain((0..=20).map(|i| Vec3::X * (1.01 + i as f32 * 0.0495)))
            .collect();
        let mut weights = Vec::new();
        let mut blend = Vec::new();
        for (v, p) in rest.iter().enumerate() {
            let b = 1.0 / (1.0 + (-(p.x - 1.005) / 0.02).exp());
            blend.extend([1.0 - b, b]);
            weights.extend(if v <= 20 { [1.0, 0.0] } else { [0.0, 1.0] });
        }
        let rig = HandleRig {
            names: vec!["a".into(), "b".into()],
            handles: HandleRig::centroids(&rest, &weights, 2),
            weights,
            blend: Some(blend),
            chains: Vec::new(),
            skeleton_joints: Vec::new(),
            rest_turns: Vec::new(),
            twins: Vec::new(),
        };
        let plain = Articulation::new(&rest, &rig);
        assert!(plain.joints()[0].bound, "the pivot is the pieces' contact");
        let floored = plain.clone().with_floor(DEFAULT_FLOOR);
        // The network throws the second piece off sideways.
        let mut frame = HandleFrame::rest(2);
        frame.local_translation[1] = Vec3::new(0.0, 0.3, 0.0);
        let open = plain.gap(&frame);
        let (anchored, held) = (
            plain.gap(&plain.project_frame(&frame, &[])),
            floored.gap(&floored.project_frame(&frame, &[])),
        );
        assert!(
            anchored > 0.5 * open,
            "the anchor keeps the piece off: {open} → {anchored}"
        );
        assert!(
            held < 0.02 * open,
            "the floor closes the seam: {open} → {held}"
        );
        // A blended joint (the smooth bar) closes by its overlap alone, floor or not.
        let (rest, rig) = bar();
        let art = Articulation::new(&rest, &rig);
        assert!(art.joints().iter().all(|j| !j.bound));
        let mut frame = HandleFrame::rest(3);
        frame.local_translation[2] = Vec3::new(0.4, -0.3, 0.0);
        assert_eq!(
            art.project_frame(&frame, &[]),
            art.clone()
                .with_floor(DEFAULT_FLOOR)
                .project_frame(&frame, &[])
        );
    }
}
