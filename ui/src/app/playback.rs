//! Playback: the motion on screen (the streamed preview or the current take), the clock that plays it,
//! and where its handles and body are in the frame shown.

use super::state::TapmoApp;
use tapmo::motion::HandleMotion;

impl TapmoApp {
    /// The motion on screen: the streamed preview while generating, else the current take.
    pub(super) fn shown_motion(&self) -> Option<&HandleMotion> {
        if let Some((_, _, m)) = &self.rt.preview {
            return Some(m);
        }
        self.rt
            .current
            .and_then(|i| self.rt.takes.get(i))
            .map(|t| &t.motion)
    }

    pub(super) fn advance(&mut self, dt: f32) {
        let duration = self.shown_motion().map(|m| m.duration()).unwrap_or(0.0);
        if self.rt.playing && duration > 0.0 {
            self.rt.time += dt * self.speed;
            if self.rt.time > duration {
                self.rt.time = if self.looping {
                    self.rt.time % duration
                } else {
                    duration
                };
            }
        }
    }

    /// How far the body (the mean of its handle centres) has moved over the ground from the rest pose
    /// in the frame on screen.
    pub(super) fn body_shift(&self) -> glam::Vec3 {
        let Some(rig) = &self.rt.rig else {
            return glam::Vec3::ZERO;
        };
        let now = self.handle_positions();
        if now.is_empty() || rig.handles.is_empty() {
            return glam::Vec3::ZERO;
        }
        let mean = |p: &[glam::Vec3]| p.iter().copied().sum::<glam::Vec3>() / p.len() as f32;
        let d = mean(&now) - mean(&rig.handles);
        glam::Vec3::new(d.x, 0.0, d.z)
    }

    /// Handle positions of the frame on screen.
    pub(super) fn handle_positions(&self) -> Vec<glam::Vec3> {
        let Some(rig) = &self.rt.rig else {
            return Vec::new();
        };
        match self.shown_motion() {
            Some(m) if m.frame_count() > 0 => {
                let f = ((self.rt.time * m.fps) as usize).min(m.frame_count() - 1);
                m.handle_positions(f, &rig.handles)
            }
            _ => rig.handles.clone(),
        }
    }
}
