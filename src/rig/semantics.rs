//! Canonical body parts from bone names, so that handle k means the same part on every character.
//!
//! | slot | part | bone names (case-insensitive; side from `.L`/`_L`/`Left`/`l_` …) |
//! |---|---|---|
//! | 0 | hips (root) | hips, pelvis |
//! | 1 | spine | spine, spine1, abdomen, waist |
//! | 2 | chest | chest, spine2/3, upperchest, torso |
//! | 3 | neck | neck |
//! | 4 | head | head, jaw, eye, ear, hat, skull |
//! | 5 / 8 | left / right upper arm | shoulder, clavicle, upperarm, arm |
//! | 6 / 9 | left / right forearm | forearm, lowerarm, elbow |
//! | 7 / 10 | left / right hand | hand, wrist, palm, fingers, thumb, index, middle, ring, pinky |
//! | 11 / 14 | left / right thigh | thigh, upperleg, upleg |
//! | 12 / 15 | left / right shin | shin, lowerleg, calf, knee, leg |
//! | 13 / 16 | left / right foot | foot, toe, ankle |
//! | 17 | tail | tail |
//!
//! Slots 18…K−1 are free for parts without a canonical name.

pub const SLOT_NAMES: [&str; 18] = [
    "hips",
    "spine",
    "chest",
    "neck",
    "head",
    "upper_arm.L",
    "forearm.L",
    "hand.L",
    "upper_arm.R",
    "forearm.R",
    "hand.R",
    "thigh.L",
    "shin.L",
    "foot.L",
    "thigh.R",
    "shin.R",
    "foot.R",
    "tail",
];

pub const HIPS: usize = 0;

/// Which side a bone name is on, if any.
fn side(name: &str) -> Option<bool> {
    let n = name.to_ascii_lowercase();
    let left = n.ends_with(".l")
        || n.ends_with("_l")
        || n.ends_with(" l")
        || n.contains("left")
        || n.starts_with("l_")
        || n.contains(".l.")
        || n.contains("_l_");
    let right = n.ends_with(".r")
        || n.ends_with("_r")
        || n.ends_with(" r")
        || n.contains("right")
        || n.starts_with("r_")
        || n.contains(".r.")
        || n.contains("_r_");
    match (left, right) {
        (true, false) => Some(true),
        (false, true) => Some(false),
        _ => None,
    }
}

/// A bone that [`slot_of`] files under a slot it only borders (a clavicle under the upper arm, toes under
/// the foot, fingers under the hand). When a skeleton has both, the slot's own bone takes the slot's
/// handle and these get handles of their own: an upper-arm handle that also holds the shoulder cannot
/// turn the arm up without dragging the shoulder (the arm stopped at shoulder height).
pub fn borders_its_slot(name: &str) -> bool {
    let n = name.to_ascii_lowercase();
    [
        "shoulder", "clavicle", "toe", "finger", "thumb", "index", "middle", "ring", "pinky",
    ]
    .iter()
    .any(|k| n.contains(k))
}

/// The canonical slot of a bone name, if it has one.
pub fn slot_of(name: &str) -> Option<usize> {
    let n = name.to_ascii_lowercase();
    let has = |keys: &[&str]| keys.iter().any(|k| n.contains(k));
    if has(&["tail"]) {
        return Some(17);
    }
    if has(&["hip", "pelvis"]) && !has(&["thigh"]) {
        return Some(0);
    }
    let sided = |left: usize, right: usize| side(&n).map(|l| if l { left } else { right });
    if has(&[
        "hand", "wrist", "palm", "finger", "thumb", "index", "middle", "ring", "pinky",
    ]) {
        return sided(7, 10);
    }
    if has(&["forearm", "lowerarm", "lower_arm", "elbow"]) {
        return sided(6, 9);
    }
    if has(&["shoulder", "clavicle", "upperarm", "upper_arm", "arm"]) {
        return sided(5, 8);
    }
    if has(&["foot", "toe", "ankle", "heel"]) {
        return sided(13, 16);
    }
    if has(&["thigh", "upperleg", "upper_leg", "upleg"]) {
        return sided(11, 14);
    }
    if has(&["shin", "lowerleg", "lower_leg", "calf", "knee", "leg"]) {
        return sided(12, 15);
    }
    if has(&["neck"]) {
        return Some(3);
    }
    if has(&["head", "jaw", "eye", "ear", "skull", "hat"]) {
        return Some(4);
    }
    if has(&[
        "chest",
        "upperchest",
        "torso",
        "spine2",
        "spine3",
        "spine.002",
        "spine.003",
    ]) {
        return Some(2);
    }
    if has(&["spine", "abdomen", "waist", "belly"]) {
        return Some(1);
    }
    None
}

/// Slots of every joint; a skeleton counts as mapped when it names enough distinct parts of a body.
pub fn skeleton_slots(names: &[String]) -> Option<Vec<Option<usize>>> {
    let slots: Vec<Option<usize>> = names.iter().map(|n| slot_of(n)).collect();
    let mut seen = [false; 18];
    for s in slots.iter().flatten() {
        seen[*s] = true;
    }
    // A humanoid-like body: head, both arms or both legs, and a spine or hips.
    let body = seen[4]
        && ((seen[5] && seen[8]) || (seen[11] && seen[14]) || (seen[12] && seen[15]))
        && (seen[0] || seen[1] || seen[2]);
    body.then_some(slots)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn common_rig_names_map() {
        for (name, slot) in [
            ("Hips", 0),
            ("mixamorig:Spine", 1),
            ("Chest", 2),
            ("Neck", 3),
            ("Head", 4),
            ("UpperArm.L", 5),
            ("LowerArm_R", 9),
            ("Hand.R", 10),
            ("Index2.L", 7),
            ("UpperLeg.L", 11),
            ("LowerLeg.R", 15),
            ("Foot.L", 13),
            ("LeftFoot", 13),
            ("Tail2", 17),
            ("Shoulder_L", 5),
        ] {
            assert_eq!(slot_of(name), Some(slot), "{name}");
        }
        assert_eq!(slot_of("Root"), None);
        assert_eq!(slot_of("Hand"), None, "a hand without a side has no slot");
    }
}
