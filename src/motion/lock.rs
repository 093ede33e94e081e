//! What a locked regeneration keeps of a take: a preset over the handles' body-part semantics, or the
//! handles the user picked. Saved in project files, so the readers of old projects keep working.

use super::HandleRig;

/// Lock presets over the handles' body-part semantics.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum BodyPreset {
    /// Root, thighs, shins, feet, and every other handle centred below the root.
    LowerBody,
    /// Everything else: spine, chest, neck, head, arms, hands.
    UpperBody,
}

/// What a locked regeneration keeps of the base take: a preset, or handles the user picked.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(untagged)]
pub enum Keep {
    Preset(BodyPreset),
    /// Handle indices (out-of-range ones are ignored).
    Handles(Vec<usize>),
}

impl From<BodyPreset> for Keep {
    fn from(p: BodyPreset) -> Self {
        Keep::Preset(p)
    }
}

impl Keep {
    /// The kept handles of `rig`, ascending.
    pub fn handles(&self, rig: &HandleRig) -> Vec<usize> {
        match self {
            Keep::Preset(p) => preset_handles(rig, *p),
            Keep::Handles(v) => {
                let mut v: Vec<usize> = v
                    .iter()
                    .copied()
                    .filter(|&h| h < rig.handle_count())
                    .collect();
                v.sort_unstable();
                v.dedup();
                v
            }
        }
    }

    /// `Handles` with `h` added, or removed if it was kept (a preset becomes its handles first).
    pub fn toggled(&self, rig: &HandleRig, h: usize) -> Keep {
        let mut v = self.handles(rig);
        match v.binary_search(&h) {
            Ok(i) => {
                v.remove(i);
            }
            Err(i) => v.insert(i, h),
        }
        Keep::Handles(v)
    }
}

/// The handles of a preset. Handle k of the shipped predictor is trained to mean canonical slot k
/// (`rig::semantics::SLOT_NAMES`); handles past the named slots are split by height around the root.
pub fn preset_handles(rig: &HandleRig, preset: BodyPreset) -> Vec<usize> {
    use crate::rig::semantics::SLOT_NAMES;
    let root_y = rig.handles.first().map(|h| h.y).unwrap_or(0.0);
    let lower = |h: usize| -> bool {
        match SLOT_NAMES.get(h) {
            _ if h == 0 => true,
            Some(name) if *name == "tail" => true,
            Some(name) => ["thigh", "shin", "foot"]
                .iter()
                .any(|k| name.starts_with(k)),
            None => rig.handles[h].y < root_y,
        }
    };
    // A chain's handles go with its tip (the predicted handle): whatever slots its free handles had.
    let k = rig.handle_count();
    let mut goes_with: Vec<usize> = (0..k).collect();
    for chain in &rig.chains {
        if let Some(&tip) = chain.handles.last().filter(|&&t| t < k) {
            for &h in chain.handles.iter().filter(|&&h| h < k) {
                goes_with[h] = tip;
            }
        }
    }
    // A twin goes with the handle it copies: a quadruped's front legs are legs too.
    for t in rig.twins.iter().filter(|t| t.handle < k && t.of < k) {
        goes_with[t.handle] = t.of;
    }
    (0..rig.handle_count())
        .filter(|&h| lower(goes_with[h]) == (preset == BodyPreset::LowerBody))
        .collect()
}

/// Which handles a preset lock keeps, as a mask over the rig's handles.
pub fn handle_mask(k: usize, handles: &[usize]) -> Vec<bool> {
    let mut m = vec![false; k];
    for &h in handles.iter().filter(|&&h| h < k) {
        m[h] = true;
    }
    m
}

/// Three handles for tests: hips and chest on the axis (torso), one arm far out.
#[cfg(test)]
pub(crate) fn three_handle_rig() -> HandleRig {
    use glam::Vec3;
    HandleRig {
        names: vec!["hips".into(), "chest".into(), "arm".into()],
        handles: vec![
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(0.0, 0.15, 0.0),
            Vec3::new(0.4, 0.2, 0.0),
        ],
        weights: vec![1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        blend: None,
        chains: Vec::new(),
        skeleton_joints: Vec::new(),
        rest_turns: Vec::new(),
        twins: Vec::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn picked_handles_toggle_and_old_preset_locks_still_read() {
        let r = three_handle_rig();
        let k = Keep::Handles(vec![2, 1, 99, 1]);
        assert_eq!(k.handles(&r), vec![1, 2]);
        assert_eq!(k.toggled(&r, 1).handles(&r), vec![2]);
        assert_eq!(k.toggled(&r, 0).handles(&r), vec![0, 1, 2]);
        let lower = Keep::Preset(BodyPreset::LowerBody);
        let picked = lower.toggled(&r, 0);
        assert!(!picked.handles(&r).contains(&0));
        // Projects written before picking existed store the preset's name.
        let old: Keep = serde_json::from_str("\"LowerBody\"").unwrap();
        assert_eq!(old, lower);
        let json = serde_json::to_string(&Keep::Handles(vec![2, 5])).unwrap();
        assert_eq!(
            serde_json::from_str::<Keep>(&json).unwrap(),
            Keep::Handles(vec![2, 5])
        );
    }
}
