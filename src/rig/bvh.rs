//! BVH motion capture: reader (any rotation order, 3 or 6 channels per joint, any frame time) and writer.
//!
//! A joint's position channels replace its OFFSET (Blender's reading); rotations compose in the listed order.
//! End Sites carry no motion and are dropped. Units: BVH files are usually centimetres; [`BvhUnits::Auto`]
//! takes a rest skeleton taller than 3 units as centimetres.

use glam::{Mat4, Quat, Vec3};
use std::fmt::Write as _;
use std::path::Path;

use super::{Clip, FPS, Skeleton};
use crate::error::{Error, Result, read_file};
use crate::math::Transform;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ChannelKind {
    Xposition,
    Yposition,
    Zposition,
    Xrotation,
    Yrotation,
    Zrotation,
}

impl ChannelKind {
    fn parse(s: &str) -> Option<Self> {
        Some(match s.to_ascii_lowercase().as_str() {
            "xposition" => Self::Xposition,
            "yposition" => Self::Yposition,
            "zposition" => Self::Zposition,
            "xrotation" => Self::Xrotation,
            "yrotation" => Self::Yrotation,
            "zrotation" => Self::Zrotation,
            _ => return None,
        })
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum BvhUnits {
    /// Centimetres if the rest skeleton is taller than 3 units, else metres.
    Auto,
    /// Multiply every length by this to get metres.
    Scale(f32),
}

/// A BVH file as read: skeleton and clip at the file's own frame rate, in metres.
#[derive(Clone, Debug)]
pub struct Bvh {
    pub skeleton: Skeleton,
    pub clip: Clip,
    pub channels: Vec<Vec<ChannelKind>>,
    /// Metres per file unit that was applied.
    pub scale: f32,
}

/// Reads a BVH file and resamples its clip to 20 fps.
pub fn load_bvh(path: &Path, units: BvhUnits) -> Result<(Skeleton, Clip)> {
    let bytes = read_file(path)?;
    let text = std::str::from_utf8(&bytes)
        .map_err(|e| Error::format(path, "text", format!("not UTF-8: {e}")))?;
    let bvh = parse_bvh(path, text, units)?;
    Ok((bvh.skeleton, bvh.clip.resample(FPS)))
}

struct Tokens<'a> {
    path: &'a Path,
    items: Vec<(usize, &'a str)>,
    pos: usize,
}

impl<'a> Tokens<'a> {
    fn new(path: &'a Path, text: &'a str) -> Self {
        let items = text
            .lines()
            .enumerate()
            .flat_map(|(l, line)| line.split_whitespace().map(move |t| (l + 1, t)))
            .collect();
        Self {
            path,
            items,
            pos: 0,
        }
    }

    fn line(&self) -> usize {
        self.items
            .get(self.pos.min(self.items.len().saturating_sub(1)))
            .map(|t| t.0)
            .unwrap_or(0)
    }

    fn err(&self, message: impl Into<String>) -> Error {
        Error::format(self.path, format!("line {}", self.line()), message)
    }

    fn next(&mut self, what: &str) -> Result<&'a str> {
        let t = self.items.get(self.pos).map(|t| t.1).ok_or_else(|| {
            Error::format(
                self.path,
                "end of file",
                format!("file ends early: expected {what}"),
            )
        })?;
        self.pos += 1;
        Ok(t)
    }

    fn expect(&mut self, word: &str) -> Result<()> {
        let t = self.next(word)?;
        if t.eq_ignore_ascii_case(word) {
            Ok(())
        } else {
            self.pos -= 1;
            Err(self.err(format!("found '{t}': expected '{word}'")))
        }
    }

    fn number(&mut self, what: &str) -> Result<f32> {
        let t = self.next(what)?;
        match t.parse::<f32>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => {
                self.pos -= 1;
                Err(self.err(format!("found '{t}': expected {what} (a finite number)")))
            }
        }
    }

    fn peek(&self) -> Option<&'a str> {
        self.items.get(self.pos).map(|t| t.1)
    }
}

const MAX_JOINTS: usize = 10_000;

/// Parses BVH text; `path` names the source in errors.
pub fn parse_bvh(path: &Path, text: &str, units: BvhUnits) -> Result<Bvh> {
    let mut tk = Tokens::new(path, text);
    tk.expect("HIERARCHY")?;
    let mut names = Vec::new();
    let mut parents = Vec::new();
    let mut offsets = Vec::new();
    let mut channels: Vec<Vec<ChannelKind>> = Vec::new();
    // Stack of open joints (None = an End Site).
    let mut stack: Vec<Option<usize>> = Vec::new();
    while let Some(word) = tk.peek() {
        match word.to_ascii_uppercase().as_str() {
            "ROOT" | "JOINT" => {
                let is_root = word.eq_ignore_ascii_case("ROOT");
                tk.next("ROOT")?;
                let name = tk.next("a joint name")?.to_string();
                let parent = match stack.last() {
                    Some(Some(p)) => Some(*p),
                    Some(None) => return Err(tk.err("a joint inside an End Site")),
                    None if is_root => None,
                    None => return Err(tk.err("JOINT outside a ROOT: expected ROOT first")),
                };
                tk.expect("{")?;
                tk.expect("OFFSET")?;
                let o = Vec3::new(
                    tk.number("OFFSET x")?,
                    tk.number("OFFSET y")?,
                    tk.number("OFFSET z")?,
                );
                tk.expect("CHANNELS")?;
                let n = tk.number("a channel count")?;
                if !(n == 0.0 || n == 3.0 || n == 6.0) {
                    return Err(tk.err(format!(
                        "joint '{name}' has {n} channels: expected 0, 3 or 6"
                    )));
                }
                let mut ch = Vec::new();
                for _ in 0..n as usize {
                    let t = tk.next("a channel name")?;
                    ch.push(ChannelKind::parse(t).ok_or_else(|| {
                        tk.err(format!("joint '{name}': unknown channel '{t}': expected X/Y/Z position or rotation"))
                    })?);
                }
                if names.len() >= MAX_JOINTS {
                    return Err(tk.err(format!("more than {MAX_JOINTS} joints")));
                }
                names.push(name);
                parents.push(parent);
                offsets.push(o);
                channels.push(ch);
                stack.push(Some(names.len() - 1));
            }
            "END" => {
                tk.next("End")?;
                tk.expect("Site")?;
                tk.expect("{")?;
                tk.expect("OFFSET")?;
                for a in ["x", "y", "z"] {
                    tk.number(&format!("End Site OFFSET {a}"))?;
                }
                stack.push(None);
            }
            "}" => {
                tk.next("}")?;
                if stack.pop().is_none() {
                    return Err(tk.err("unmatched '}'"));
                }
            }
            "MOTION" => break,
            _ => {
                return Err(tk.err(format!(
                    "found '{word}': expected ROOT, JOINT, End Site, '}}' or MOTION"
                )));
            }
        }
    }
    if !stack.is_empty() {
        return Err(tk.err("hierarchy not closed: a '}' is missing before MOTION"));
    }
    if names.is_empty() {
        return Err(Error::format(
            path,
            "HIERARCHY",
            "no joints: expected a ROOT",
        ));
    }
    tk.expect("MOTION")?;
    tk.expect("Frames:")?;
    let frames = tk.number("the frame count")?;
    if frames < 1.0 || frames.fract() != 0.0 || frames > 10_000_000.0 {
        return Err(tk.err(format!("Frames: {frames}: expected a whole number ≥ 1")));
    }
    let frames = frames as usize;
    tk.expect("Frame")?;
    tk.expect("Time:")?;
    let frame_time = tk.number("the frame time")?;
    // Resampling to 20 fps allocates a frame per 1/20 s of the clip: a frame time of years is refused
    // (found by fuzzing: it asked for terabytes).
    if !(frame_time > 0.0 && frame_time <= 10.0) {
        return Err(tk.err(format!(
            "Frame Time {frame_time}: expected a positive number of seconds, at most 10"
        )));
    }
    if frame_time as f64 * frames as f64 > super::MAX_CLIP_SECONDS as f64 {
        return Err(tk.err(format!(
            "{frames} frames of {frame_time} s: expected a clip of at most {} hours",
            super::MAX_CLIP_SECONDS / 3600.0
        )));
    }
    let per_frame: usize = channels.iter().map(Vec::len).sum();
    let values_left = tk.items.len() - tk.pos;
    if values_left < frames * per_frame {
        let complete = values_left / per_frame.max(1);
        return Err(Error::format(
            path,
            format!("frame {}", complete + 1),
            format!(
                "{frames} frames of {per_frame} channels declared, but the data ends after {complete} complete frames"
            ),
        ));
    }

    let scale = match units {
        BvhUnits::Scale(s) => s,
        BvhUnits::Auto => {
            let rest = rest_heights(&parents, &offsets);
            if rest > 3.0 { 0.01 } else { 1.0 }
        }
    };
    let rest_local: Vec<Transform> = offsets
        .iter()
        .map(|o| Transform {
            translation: *o * scale,
            ..Default::default()
        })
        .collect();

    let mut clip_frames = Vec::with_capacity(frames);
    for f in 0..frames {
        let mut pose = Vec::with_capacity(names.len());
        for (j, ch) in channels.iter().enumerate() {
            let mut t = offsets[j];
            let mut r = Quat::IDENTITY;
            for c in ch {
                let v = tk.number(&format!("frame {} value", f + 1))?;
                match c {
                    ChannelKind::Xposition => t.x = v,
                    ChannelKind::Yposition => t.y = v,
                    ChannelKind::Zposition => t.z = v,
                    ChannelKind::Xrotation => r *= Quat::from_rotation_x(v.to_radians()),
                    ChannelKind::Yrotation => r *= Quat::from_rotation_y(v.to_radians()),
                    ChannelKind::Zrotation => r *= Quat::from_rotation_z(v.to_radians()),
                }
            }
            pose.push(Transform {
                translation: t * scale,
                rotation: r.normalize(),
                scale: Vec3::ONE,
            });
        }
        clip_frames.push(pose);
    }
    let name = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "bvh".into());
    Ok(Bvh {
        skeleton: Skeleton {
            names,
            parents,
            rest_local,
        },
        clip: Clip {
            name,
            fps: 1.0 / frame_time,
            frames: clip_frames,
        },
        channels,
        scale,
    })
}

fn rest_heights(parents: &[Option<usize>], offsets: &[Vec3]) -> f32 {
    let mut world = vec![Vec3::ZERO; offsets.len()];
    for j in 0..offsets.len() {
        world[j] = offsets[j] + parents[j].map(|p| world[p]).unwrap_or(Vec3::ZERO);
    }
    let (lo, hi) = world.iter().fold((f32::MAX, f32::MIN), |(lo, hi), p| {
        (lo.min(p.y), hi.max(p.y))
    });
    (hi - lo).max(0.0)
}

/// The same motion on a skeleton without scale (BVH has none): every joint keeps its world position and
/// its world orientation with the scale taken out, rest and frames alike. Identity for unscaled rigs.
pub fn without_scale(skeleton: &Skeleton, clip: &Clip) -> (Skeleton, Clip) {
    let strip = |world: &[Mat4]| -> Vec<Transform> {
        let rigid: Vec<(Quat, Vec3)> = world
            .iter()
            .map(|m| {
                let (_, r, t) = m.to_scale_rotation_translation();
                (r.normalize(), t)
            })
            .collect();
        (0..skeleton.len())
            .map(|j| {
                let (r, t) = rigid[j];
                match skeleton.parents[j] {
                    Some(p) => {
                        let (rp, tp) = rigid[p];
                        Transform {
                            translation: rp.inverse() * (t - tp),
                            rotation: (rp.inverse() * r).normalize(),
                            scale: Vec3::ONE,
                        }
                    }
                    None => Transform {
                        translation: t,
                        rotation: r,
                        scale: Vec3::ONE,
                    },
                }
            })
            .collect()
    };
    let sk = Skeleton {
        names: skeleton.names.clone(),
        parents: skeleton.parents.clone(),
        rest_local: strip(&skeleton.rest_world_from_joint()),
    };
    let frames = clip
        .frames
        .iter()
        .map(|f| strip(&skeleton.world_from_joint(f)))
        .collect();
    (
        sk,
        Clip {
            name: clip.name.clone(),
            fps: clip.fps,
            frames,
        },
    )
}

/// Writes a skeleton and clip as BVH in `units_per_metre` (100 for centimetres). Roots and joints whose
/// translation moves get 6 channels, the rest 3; rotations are written in Z X Y order.
pub fn write_bvh(skeleton: &Skeleton, clip: &Clip, units_per_metre: f32) -> String {
    let moves: Vec<bool> = (0..skeleton.len())
        .map(|j| {
            skeleton.parents[j].is_none()
                || clip.frames.iter().any(|f| {
                    (f[j].translation - skeleton.rest_local[j].translation).length() > 1e-6
                })
        })
        .collect();
    let mut s = String::from("HIERARCHY\n");
    fn joint(s: &mut String, sk: &Skeleton, moves: &[bool], j: usize, depth: usize, u: f32) {
        let ind = "  ".repeat(depth);
        let kw = if sk.parents[j].is_none() {
            "ROOT"
        } else {
            "JOINT"
        };
        let o = sk.rest_local[j].translation * u;
        let _ = writeln!(
            s,
            "{ind}{kw} {}\n{ind}{{\n{ind}  OFFSET {} {} {}",
            sk.names[j], o.x, o.y, o.z
        );
        if moves[j] {
            let _ = writeln!(
                s,
                "{ind}  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation"
            );
        } else {
            let _ = writeln!(s, "{ind}  CHANNELS 3 Zrotation Xrotation Yrotation");
        }
        let children: Vec<usize> = sk.children(j).collect();
        if children.is_empty() {
            let _ = writeln!(
                s,
                "{ind}  End Site\n{ind}  {{\n{ind}    OFFSET 0 0 0\n{ind}  }}"
            );
        }
        for c in children {
            joint(s, sk, moves, c, depth + 1, u);
        }
        let _ = writeln!(s, "{ind}}}");
    }
    for r in (0..skeleton.len()).filter(|&j| skeleton.parents[j].is_none()) {
        joint(&mut s, skeleton, &moves, r, 0, units_per_metre);
    }
    let _ = writeln!(
        s,
        "MOTION\nFrames: {}\nFrame Time: {}",
        clip.frames.len(),
        1.0 / clip.fps
    );
    // Channel values must follow the hierarchy's depth-first order, which `joint` wrote.
    let mut order = Vec::new();
    fn dfs(sk: &Skeleton, j: usize, order: &mut Vec<usize>) {
        order.push(j);
        for c in sk.children(j) {
            dfs(sk, c, order);
        }
    }
    for r in (0..skeleton.len()).filter(|&j| skeleton.parents[j].is_none()) {
        dfs(skeleton, r, &mut order);
    }
    for frame in &clip.frames {
        let mut vals: Vec<String> = Vec::new();
        for &j in &order {
            let t = frame[j];
            if moves[j] {
                let p = t.translation * units_per_metre;
                vals.extend([p.x, p.y, p.z].map(|v| v.to_string()));
            }
            let (z, x, y) = t.rotation.to_euler(glam::EulerRot::ZXY);
            vals.extend([z, x, y].map(|v| v.to_degrees().to_string()));
        }
        let _ = writeln!(s, "{}", vals.join(" "));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    const SMALL: &str = "HIERARCHY
ROOT hips
{
  OFFSET 0 90 0
  CHANNELS 6 Xposition Yposition Zposition Yrotation Xrotation Zrotation
  JOINT leg
  {
    OFFSET 0 -45 0
    CHANNELS 3 Xrotation Zrotation Yrotation
    End Site
    {
      OFFSET 0 -45 0
    }
  }
}
MOTION
Frames: 3
Frame Time: 0.5
0 90 0 0 0 0 0 0 0
10 90 0 90 0 0 90 0 0
20 90 0 0 0 0 0 0 0
";

    #[test]
    fn parses_orders_and_units() {
        let b = parse_bvh(Path::new("small.bvh"), SMALL, BvhUnits::Scale(0.01)).unwrap();
        assert_eq!(b.skeleton.names, vec!["hips", "leg"]);
        assert_eq!(b.clip.fps, 2.0);
        let f1 = &b.clip.frames[1];
        assert!((f1[0].translation - Vec3::new(0.1, 0.9, 0.0)).length() < 1e-6);
        assert!(
            f1[0]
                .rotation
                .angle_between(Quat::from_rotation_y(std::f32::consts::FRAC_PI_2))
                < 1e-5
        );
        // The leg turns 90° about X (its tip goes to −Z), then the hips' 90° yaw carries −Z to −X.
        let w = b.skeleton.world_from_joint(f1);
        let tip = w[1].transform_point3(Vec3::new(0.0, -0.45, 0.0));
        assert!(
            (tip - Vec3::new(0.1 - 0.45, 0.45, 0.0)).length() < 1e-4,
            "{tip}"
        );
    }

    #[test]
    fn write_read_round_trip() {
        let b = parse_bvh(Path::new("small.bvh"), SMALL, BvhUnits::Scale(0.01)).unwrap();
        let text = write_bvh(&b.skeleton, &b.clip, 100.0);
        let c = parse_bvh(Path::new("again.bvh"), &text, BvhUnits::Scale(0.01)).unwrap();
        assert_eq!(c.skeleton.names, b.skeleton.names);
        for (fa, fb) in b.clip.frames.iter().zip(&c.clip.frames) {
            for (a, b) in fa.iter().zip(fb) {
                assert!((a.translation - b.translation).length() < 1e-5);
                assert!(a.rotation.angle_between(b.rotation) < 1e-4);
            }
        }
    }
}
