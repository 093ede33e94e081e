//! How high a raise take's hands go, for its captions ([`Reach`]): measured as the prompt checks measure
//! a raise (`eval::prompts`: the arm's highest point against the top of the head, while the body
//! stands), on the window's motion fitted to its cache body.

use std::collections::HashMap;

use super::cache::BodyRig;
use super::captions::{Reach, content_of_take_id, raised_hands};
use crate::eval::prompts::{Check, Probe, figure, passes};
use crate::motion::HandleMotion;

/// The probes of the bodies windows play on, made once per body; `None` for a body the checks cannot
/// read (no arms or head where a standing figure has them).
#[derive(Default)]
pub struct Probes(HashMap<String, Option<Probe>>);

impl Probes {
    /// The reach of a window of `take_id` (its motion on the body `body_id`, mirrored or not): which
    /// hands the take raises is in its label; a mirrored window raises the other one. The motion and
    /// the body are read only for a raise.
    pub fn reach<M: std::borrow::Borrow<HandleMotion>>(
        &mut self,
        take_id: &str,
        mirrored: bool,
        motion: impl FnOnce() -> M,
        body_id: &str,
        body: impl FnOnce() -> Option<BodyRig>,
    ) -> Reach {
        let Some([left, right]) = raised_hands(content_of_take_id(take_id)) else {
            return Reach::Unmeasured;
        };
        let probe = self
            .0
            .entry(body_id.to_string())
            .or_insert_with(|| body().and_then(|b| Probe::new(&b).ok()));
        let Some(probe) = probe else {
            return Reach::Unmeasured;
        };
        let [left, right] = if mirrored {
            [right, left]
        } else {
            [left, right]
        };
        let motion = motion();
        let above = [(left, Check::LeftHandUp), (right, Check::RightHandUp)]
            .into_iter()
            .filter(|(raised, _)| *raised)
            .all(|(_, check)| passes(check, figure(check, motion.borrow(), probe), None));
        if above {
            Reach::AboveHead
        } else {
            Reach::BelowHead
        }
    }
}
