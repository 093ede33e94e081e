//! Finding a rig's legs: from each sole up the joints, a foot, a shin and a thigh (or a shin that
//! carries the sole, and a thigh) hanging one below the other from the body.

use glam::Vec3;

use crate::motion::feet::Feet;
use crate::motion::handle_motion::HandleRig;
use crate::rig::semantics::slot_of;

/// Each part of a leg at least this long, from joint to joint down (heights).
const SHORTEST_BONE: f32 = 0.08;
/// Each leg at least this long, hip to ankle, as a share of the body's largest extent.
const SHORTEST_LEG: f32 = 0.15;
/// A thigh or shin leans at most this far from hanging straight down at rest (radians)…
const MOST_LEAN: f32 = std::f32::consts::FRAC_PI_4;
/// …or this far where the character's own skeleton says where its legs bend: mech George's legs
/// zigzag (thigh 53°, mid leg 71°), and an artist's joints are no plate or gun a sole's chain runs
/// through.
const MOST_LEAN_OWN_JOINTS: f32 = 80.0 * std::f32::consts::PI / 180.0;
/// A foot's joint with the shin at least this high above the sole (heights), save where the
/// character's own skeleton places it (mech Leela's foot plates hang from the shins 0.015 above
/// their soles)…
const SOLE_TO_ANKLE: f32 = 0.02;
/// …and at most this high (heights); a higher joint above the sole is a knee…
const LONGEST_FOOT: f32 = 0.15;
/// …save where the character's own skeleton says it is the foot's: a digitigrade mech stands on a
/// lower leg that its rig gives the foot (George's ankle joint at 0.19 of its height).
const LONGEST_FOOT_OWN_JOINTS: f32 = 0.3;

/// Where handle `lower` hangs from handle `upper`: their pivot, and how much they share.
struct Link {
    lower: usize,
    upper: usize,
    pivot: Vec3,
    weight: f32,
}

impl Link {
    fn of(lower: usize, upper: usize, pivot: Vec3, weight: f32) -> Self {
        Self {
            lower,
            upper,
            pivot,
            weight,
        }
    }
}

/// A leg: the handle it hangs from, its thigh, shin and foot, and the rest pivots between them.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Leg {
    pub(super) body: usize,
    pub(super) thigh: usize,
    pub(super) shin: usize,
    pub(super) foot: usize,
    pub(super) hip: Vec3,
    pub(super) knee: Vec3,
    pub(super) ankle: Vec3,
    /// The sole's rest centre: the foot points from the ankle towards it.
    pub(super) sole: Vec3,
}

impl Leg {
    /// Thigh, shin and foot; the shin twice where it carries the sole itself.
    pub(super) fn handles(&self) -> [usize; 3] {
        [self.thigh, self.shin, self.foot]
    }

    pub(super) fn parts(&self) -> Vec<usize> {
        let mut p = self.handles().to_vec();
        p.dedup();
        p
    }
}

/// The legs of a rig, ready to make its motions step.
#[derive(Clone, Debug)]
pub struct Legs {
    pub(super) legs: Vec<Leg>,
    pub(super) handles: Vec<Vec3>,
    /// Per handle, the leg part it hangs from (itself for a leg's part): `(leg, part)`.
    pub(super) follows: Vec<Option<(usize, usize)>>,
    pub(super) height: f32,
}

impl Legs {
    /// The legs under `feet`; `None` where fewer than two feet end a leg ([`Legs::find`] says why).
    pub fn new(rest: &[Vec3], rig: &HandleRig, feet: &Feet) -> Option<Self> {
        Self::find(rest, rig, feet).ok()
    }

    /// The legs of `rig` (its feet found on `rest` first), or why there are none to step: what `tapmo
    /// rig` and the app's status report.
    pub fn of_rig(rest: &[Vec3], rig: &HandleRig) -> Result<Self, String> {
        let feet = Feet::new(rest, rig).ok_or("fewer than two feet on the ground")?;
        Self::find(rest, rig, &feet)
    }

    /// The legs under `feet`, or why there are none to step.
    pub fn find(rest: &[Vec3], rig: &HandleRig, feet: &Feet) -> Result<Self, String> {
        let (ground, height) = feet.ground_and_height();
        // Where a rigged character's own skeleton joins the handles, its joints say what hangs from
        // what; elsewhere the overlaps of the blend do, both ways.
        let (links, tree): (Vec<Link>, Vec<Option<usize>>) = if rig.skeleton_joints.is_empty() {
            let articulation = crate::motion::Articulation::new(rest, rig);
            let links = (articulation.joints().iter())
                .flat_map(|j| {
                    [
                        Link::of(j.a, j.b, j.pivot, j.weight),
                        Link::of(j.b, j.a, j.pivot, j.weight),
                    ]
                })
                .collect();
            let tree = articulation
                .tree()
                .iter()
                .map(|p| p.map(|(p, _)| p))
                .collect();
            (links, tree)
        } else {
            let mut tree = vec![None; rig.handle_count()];
            for j in &rig.skeleton_joints {
                if let Some(t) = tree.get_mut(j.child) {
                    *t = Some(j.parent);
                }
            }
            let links = (rig.skeleton_joints.iter())
                .map(|j| Link::of(j.child, j.parent, j.pivot, 1.0))
                .collect();
            (links, tree)
        };
        let own_joints = !rig.skeleton_joints.is_empty();
        let (sole_to_ankle, longest_foot, most_lean) = if own_joints {
            (0.0, LONGEST_FOOT_OWN_JOINTS, MOST_LEAN_OWN_JOINTS)
        } else {
            (SOLE_TO_ANKLE, LONGEST_FOOT, MOST_LEAN)
        };
        let carriers: Vec<usize> = (feet.soles().iter())
            .filter_map(|sole| Some(rig.dominant(*sole.first()? as usize)))
            .collect();
        let bone = SHORTEST_BONE * height;
        // Where the handles' names say which part each is (the predictor's canonical slots, or a
        // skeleton's bone names), a leg is a thigh, shin and foot of one side hanging from the torso;
        // a sole carried by anything else (a fish's fin, a hand) is no foot.
        let slots: Vec<Option<usize>> = (rig.names.iter())
            .map(|n| {
                if n.ends_with("root") {
                    Some(0)
                } else {
                    slot_of(n)
                }
            })
            .collect();
        let named = slots.iter().filter(|s| s.is_some()).count() * 2 > slots.len();
        let slot = |h: usize| slots.get(h).copied().flatten();
        // A quadruped whose front legs `handles::four_legs` laid on the arm slots (they are its
        // rig's twins) stands on them too; a humanoid's hanging hands are never feet.
        let on_four = !rig.twins.is_empty();
        let leg_part = |h: usize| slot(h).and_then(|s| leg_slot(s, on_four));
        let may_hang = |lower: usize, up: usize| {
            if !named {
                return true;
            }
            match (leg_part(lower), leg_part(up)) {
                (Some((limb, a)), Some((l, b))) => limb == l && b < a,
                (Some((_, 0)), None) => slot(up).is_some_and(|s| s <= 2),
                _ => false,
            }
        };
        // What `h` hangs from: its parent in the tree, or else its heaviest link, to a handle not in
        // `skip` whose pivot is higher than `below`.
        let upper = |h: usize, below: f32, skip: &[usize]| {
            let fits = |l: &&Link| {
                l.lower == h
                    && l.upper != h
                    && !skip.contains(&l.upper)
                    && l.pivot.y >= below
                    && may_hang(l.lower, l.upper)
            };
            let parent = tree.get(h).copied().flatten();
            (links.iter().filter(fits))
                .max_by(|x, y| {
                    let key = |l: &Link| (Some(l.upper) == parent, l.weight);
                    let (a, b) = (key(x), key(y));
                    a.0.cmp(&b.0).then(a.1.total_cmp(&b.1))
                })
                .map(|l| (l.upper, l.pivot))
        };
        // Each sole's carrier and the part above it, then (where the carrier is a foot under a shin)
        // the part above that: the parts of every leg, before any leg's body is chosen among the rest.
        let mut chains: Vec<(Vec<usize>, Vec<Vec3>, Vec3)> = Vec::new();
        for (sole, &carrier) in feet.soles().iter().zip(&carriers) {
            if named && leg_part(carrier).is_none_or(|(_, level)| level == 0) {
                continue;
            }
            let centre = sole.iter().map(|&v| rest[v as usize]).sum::<Vec3>() / sole.len() as f32;
            // A humanoid's sole may be shared by its foot and its shin: then the shin is the part above
            // the foot. (A quadruped's hind legs step as they did on the shins that carry them.)
            let others: Vec<usize> = carriers.iter().copied().filter(|&c| c != carrier).collect();
            let below = centre.y + sole_to_ankle * height;
            let Some((above, joint)) = (upper(carrier, below, &[]))
                .filter(|(above, _)| {
                    !others.contains(above) || (named && !on_four && leg_part(*above).is_some())
                })
                .or_else(|| upper(carrier, below, &carriers))
            else {
                continue;
            };
            // A foot: its joint with the shin low, and a thigh a bone above the shin. Where the names
            // (a skeleton's or the predictor's slots) say the carrier is a shin, it is none however
            // low its knee: such a leg was dropped, now it steps on two parts (the Knight's short legs).
            let is_foot = !named || leg_part(carrier).is_some_and(|(_, level)| level == 2);
            let foot = (is_foot && joint.y - ground <= longest_foot * height)
                .then(|| upper(above, joint.y + bone, &carriers))
                .flatten();
            match foot {
                _ if named
                    && leg_part(above).is_some_and(|(_, level)| level > 0)
                    && foot.is_none() =>
                {
                    continue;
                }
                Some((thigh, knee)) => {
                    chains.push((vec![thigh, above, carrier], vec![knee, joint], centre))
                }
                None => chains.push((vec![above, carrier], vec![joint], centre)),
            }
        }
        // A sole whose carrier is the shin of another sole's leg is that foot's too.
        let within: Vec<usize> = (chains.iter())
            .flat_map(|c| c.0[..c.0.len() - 1].to_vec())
            .collect();
        chains.retain(|c| !within.contains(&c.0[c.0.len() - 1]));
        let parts: Vec<usize> = chains.iter().flat_map(|c| c.0.clone()).collect();
        let mut legs: Vec<Leg> = Vec::new();
        for (chain, pivots, sole) in &chains {
            let Some((body, hip)) = upper(chain[0], pivots[0].y + bone, &parts) else {
                continue;
            };
            let (thigh, shin, foot) = match chain[..] {
                [t, s, f] => (t, s, f),
                [t, s] => (t, s, s),
                _ => continue,
            };
            // A foot's IK moves its ankle; a shin that carries the sole moves the sole's centre.
            let (knee, ankle) = match pivots[..] {
                [k, a] => (k, a),
                [k] => (k, *sole),
                _ => continue,
            };
            let thigh_slot = leg_part(thigh).map(|(_, level)| level);
            if [foot, shin, thigh].contains(&0) || (named && thigh_slot != Some(0)) {
                continue;
            }
            legs.push(Leg {
                body,
                thigh,
                shin,
                foot,
                hip,
                knee,
                ankle,
                sole: *sole,
            });
        }
        // Two feet on one shin, or a leg hanging from another's: not legs this pass can move apart.
        let parts: Vec<usize> = legs.iter().flat_map(|l| l.parts()).collect();
        let shared = |l: &Leg| {
            l.parts()
                .iter()
                .any(|h| parts.iter().filter(|p| *p == h).count() > 1)
                || parts.contains(&l.body)
        };
        // A body on four legs steps on all four or none: the Stegosaurus stepping on its hind legs
        // alone dragged its front ones.
        if legs.len() < 2 || (on_four && legs.len() < 4) {
            return Err(format!(
                "{} of {} feet end a leg of a thigh and a shin hanging from the body",
                legs.len(),
                chains.len().max(feet.count())
            ));
        }
        if legs.iter().any(shared) {
            return Err("two feet hang from one leg".into());
        }
        // Legs hold the body up: a fish's fins under its belly, or a lizard's stubs, are not walked on.
        // Thigh and shin hang down at rest: a plate or a gun that a sole's chain runs through is no leg.
        let down = |a: Vec3, b: Vec3| (b - a).normalize_or_zero().dot(Vec3::NEG_Y);
        if let Some(l) =
            (legs.iter()).find(|l| down(l.hip, l.knee).min(down(l.knee, l.ankle)) < most_lean.cos())
        {
            return Err(format!(
                "a leg leans {:.0}° from hanging down at rest (at most {:.0}°)",
                down(l.hip, l.knee)
                    .min(down(l.knee, l.ankle))
                    .clamp(-1.0, 1.0)
                    .acos()
                    .to_degrees(),
                most_lean.to_degrees()
            ));
        }
        let extent = crate::math::Aabb::from_points(rest).map_or(0.0, |b| b.size().max_element());
        let length = |l: &Leg| (l.knee - l.hip).length() + (l.ankle - l.knee).length();
        if let Some(l) = legs.iter().find(|l| length(l) < SHORTEST_LEG * extent) {
            return Err(format!(
                "its legs are short for its size (one {:.0} % of its largest extent, at least {:.0} % \
                 hold a body up)",
                100.0 * length(l) / extent,
                100.0 * SHORTEST_LEG
            ));
        }
        let k = rig.handle_count();
        let mut follows = vec![None; k];
        for (i, leg) in legs.iter().enumerate() {
            for (part, h) in leg.handles().into_iter().enumerate().rev() {
                follows[h] = Some((i, part));
            }
        }
        let largest = rig.largest_weights();
        for h in 0..k {
            // A handle that moves no vertex by more than a trace (`HandleRig::TRACE`) hangs from no
            // leg part (a leg's own parts keep theirs, set above) and is left as the motion moves it:
            // what it would carry cannot be seen, and how the motion model moves it (as its training
            // data's fits did) is part of the motion (moved with the legs, such handles made the
            // evaluator take runs and walking turns for other motions: `docs/EVAL.md`, session 37).
            if largest[h] < HandleRig::TRACE {
                continue;
            }
            // The nearest leg part up the tree (a loop-free tree from handle 0: at most k steps), for
            // a handle that hangs below that leg's hip.
            let mut at = h;
            for _ in 0..k {
                if let Some(found) = follows[at] {
                    if rig.handles[h].y < legs[found.0].hip.y {
                        follows[h] = Some(found);
                    }
                    break;
                }
                match tree.get(at).copied().flatten() {
                    Some(p) => at = p,
                    None => break,
                }
            }
        }
        Ok(Self {
            legs,
            handles: rig.handles.clone(),
            follows,
            height,
        })
    }

    pub fn count(&self) -> usize {
        self.legs.len()
    }

    /// Each leg's parts by name, from the body down: "hips → thigh.L → shin.L → foot.L".
    pub fn describe(&self, names: &[String]) -> Vec<String> {
        let name = |h: usize| names.get(h).cloned().unwrap_or_else(|| format!("h{h:02}"));
        (self.legs.iter())
            .map(|l| {
                let mut parts = vec![l.body];
                parts.extend(l.parts());
                parts.into_iter().map(name).collect::<Vec<_>>().join(" → ")
            })
            .collect()
    }

    /// The legs' mean length at rest, hip to ankle.
    pub(super) fn leg_length(&self) -> f32 {
        let sum: f32 = (self.legs.iter())
            .map(|l| (l.knee - l.hip).length() + (l.ankle - l.knee).length())
            .sum();
        sum / self.legs.len() as f32
    }

    /// Each leg's phase in the cycle: legs take turns side to side and front to back (two legs
    /// alternate, four trot, six walk in tripods).
    pub(super) fn phase_offsets(&self) -> Vec<f32> {
        let mid = self.legs.iter().map(|l| l.ankle.x).sum::<f32>() / self.legs.len() as f32;
        self.legs
            .iter()
            .map(|l| {
                let left = l.ankle.x > mid;
                // Legs on the same side, further forward (+z) than this one.
                let ahead = (self.legs.iter())
                    .filter(|o| (o.ankle.x > mid) == left && o.ankle.z > l.ankle.z)
                    .count();
                if (left as usize + ahead).is_multiple_of(2) {
                    0.0
                } else {
                    0.5
                }
            })
            .collect()
    }
}

/// A leg's canonical slot as (limb, level): level 0 the thigh, 1 the shin, 2 the foot; limbs 2 and 3
/// the legs, left and right, 0 and 1 the arms where `arms_are_legs` (a quadruped's front legs).
fn leg_slot(slot: usize, arms_are_legs: bool) -> Option<(usize, usize)> {
    match slot {
        5..=16 if slot >= 11 || arms_are_legs => Some(((slot - 5) / 3, (slot - 5) % 3)),
        _ => None,
    }
}
