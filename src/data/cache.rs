//! The handle-motion dataset cache written by `tapmo data build` and read by training and evaluation.
//!
//! # Layout of a cache folder
//! - `index.json` — [`Index`]: the bodies, the items (one motion window each, with its captions, split and
//!   fit error), per-feature mean/std over the training split, and how the cache was built. Written last, so
//!   a folder without it is an unfinished build.
//! - `motions.f32` — every item's [`HandleMotion`] data, little-endian `f32`, concatenated in item order;
//!   item `i` is `frames × stride` values starting at value `offset × stride`.
//! - `bodies/<id>.bin` — each body's rest mesh and predicted rig ([`BodyRig`]), little-endian:
//!   `b"TMBODY01"`, `u32 V, u32 T, u32 K`, then `V×3 f32` rest positions, `T×3 u32` triangles, `K×3 f32`
//!   handle centres, `V×K f32` weights.
//!
//! All positions and motions are in the body's normalised space (centred on its rest bounding box, height
//! 1), so motions of different characters share one scale.

use glam::Vec3;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

use crate::error::{Error, Result, read_file, write_atomic};
use crate::motion::{HandleMotion, HandleRig};

/// 2: motions split canonically (`motion::canonical`); 1 used the root handle's own transform as global.
pub const INDEX_VERSION: u32 = 2;
const BODY_MAGIC: &[u8; 8] = b"TMBODY01";

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, PartialOrd, Ord, Hash)]
#[serde(rename_all = "lowercase")]
pub enum Split {
    Train,
    Validation,
    Test,
}

impl Split {
    pub const ALL: [Split; 3] = [Split::Train, Split::Validation, Split::Test];

    pub fn name(self) -> &'static str {
        match self {
            Split::Train => "train",
            Split::Validation => "validation",
            Split::Test => "test",
        }
    }

    /// Deterministic split of a take id: 80 % train, 10 % validation, 10 % test.
    pub fn of_take(take: &str) -> Split {
        match (take_hash(take) >> 11) % 10 {
            0 => Split::Validation,
            1 => Split::Test,
            _ => Split::Train,
        }
    }

    /// Validation or test, half each, for a take of a character kept out of training.
    pub fn of_held_out_take(take: &str) -> Split {
        if (take_hash(take) >> 7) & 1 == 0 {
            Split::Validation
        } else {
            Split::Test
        }
    }
}

fn take_hash(take: &str) -> u64 {
    take.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
        (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
    })
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BodyEntry {
    /// `template-slim`, `template-heavy`, or the Quaternius path (`animals_pack/Horse.glb`).
    pub id: String,
    /// `template` or `quaternius`.
    pub source: String,
    pub kind: String,
    pub vertices: usize,
    /// Height of the rest mesh in metres (the unit of every position here is this height).
    pub height_m: f32,
    /// The handle predictor's 256-d shape feature of the rest mesh.
    pub shape_feature: Vec<f32>,
    /// Path of the rig file, relative to the cache folder.
    pub file: String,
}

/// Distinct captions in the order first met, each with its index: the text table the trainers encode
/// once, their examples pointing into it.
#[derive(Default)]
pub struct CaptionTable {
    ids: std::collections::HashMap<String, usize>,
    pub captions: Vec<String>,
}

impl CaptionTable {
    /// The index of each of `captions`, the new ones added.
    pub fn ids(&mut self, captions: &[String]) -> Vec<usize> {
        (captions.iter())
            .map(|c| {
                *self.ids.entry(c.clone()).or_insert_with(|| {
                    self.captions.push(c.clone());
                    self.captions.len() - 1
                })
            })
            .collect()
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Item {
    /// `<take>#<body>@<first frame>`.
    pub id: String,
    /// The take (clip) it comes from: the split is decided by this.
    pub take: String,
    /// `bandai-1`, `bandai-2` or `quaternius`.
    pub source: String,
    pub body: String,
    pub split: Split,
    pub captions: Vec<String>,
    /// First frame of the window in the take (20 fps).
    pub start: usize,
    pub frames: usize,
    /// Offset in frames into `motions.f32`.
    pub offset: usize,
    /// Mean distance between the skeleton-posed and the handle-driven vertices, % of the body's height.
    pub fit_error_pct: f32,
}

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct BuildInfo {
    pub seconds: f64,
    pub data: String,
    pub handle_weights: String,
    pub command: String,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Index {
    pub version: u32,
    pub fps: f32,
    pub handle_count: usize,
    pub stride: usize,
    pub bodies: Vec<BodyEntry>,
    pub items: Vec<Item>,
    /// Per feature over every training frame (`stride` values each); std is floored at [`STD_FLOOR`].
    pub mean: Vec<f32>,
    pub std: Vec<f32>,
    pub build: BuildInfo,
}

/// Features that never change (an unused handle's rotation) would divide by zero.
pub const STD_FLOOR: f32 = 1e-3;

/// A body's rest mesh and rig as stored in `bodies/<id>.bin`.
#[derive(Clone, Debug, PartialEq)]
pub struct BodyRig {
    pub rest: Vec<Vec3>,
    pub triangles: Vec<[u32; 3]>,
    pub rig: HandleRig,
}

impl BodyRig {
    /// The joints the sampler closes on this body ([`crate::handles::chains::network_closing`]: chains
    /// folded, limbs at the motion data's rest), closed as `joints` say.
    #[cfg(feature = "ml")]
    pub fn sampler_closing(
        &self,
        joints: &crate::motion::articulate::JointOptions,
    ) -> crate::motion::Articulation {
        crate::handles::chains::network_closing(&self.rest, &self.rig, joints)
    }

    pub fn to_bytes(&self) -> Vec<u8> {
        let k = self.rig.handle_count();
        let mut b =
            Vec::with_capacity(20 + self.rest.len() * (12 + 4 * k) + self.triangles.len() * 12);
        b.extend_from_slice(BODY_MAGIC);
        for n in [self.rest.len(), self.triangles.len(), k] {
            b.extend_from_slice(&(n as u32).to_le_bytes());
        }
        let mut f = |x: f32| b.extend_from_slice(&x.to_le_bytes());
        self.rest
            .iter()
            .for_each(|p| p.to_array().into_iter().for_each(&mut f));
        for t in &self.triangles {
            for i in t {
                b.extend_from_slice(&i.to_le_bytes());
            }
        }
        let mut f = |x: f32| b.extend_from_slice(&x.to_le_bytes());
        self.rig
            .handles
            .iter()
            .for_each(|p| p.to_array().into_iter().for_each(&mut f));
        self.rig.weights.iter().copied().for_each(f);
        b
    }

    pub fn from_bytes(path: &Path, bytes: &[u8]) -> Result<Self> {
        let bad = |what: &str| Error::format(path, "body rig", what.to_string());
        if bytes.len() < 20 || &bytes[..8] != BODY_MAGIC {
            return Err(bad("not a TMBODY01 file"));
        }
        let u = |o: usize| {
            u32::from_le_bytes([bytes[o], bytes[o + 1], bytes[o + 2], bytes[o + 3]]) as usize
        };
        let (v, t, k) = (u(8), u(12), u(16));
        let need = 20usize
            .checked_add(
                v.checked_mul(12 + 4 * k)
                    .ok_or_else(|| bad("counts overflow"))?,
            )
            .and_then(|n| n.checked_add(t.checked_mul(12)?))
            .and_then(|n| n.checked_add(k * 12))
            .ok_or_else(|| bad("counts overflow"))?;
        if bytes.len() != need || k == 0 {
            return Err(bad(&format!(
                "{} bytes, expected {need} for {v} vertices, {t} triangles, {k} handles",
                bytes.len()
            )));
        }
        let mut o = 20;
        let mut f = || {
            let x = f32::from_le_bytes([bytes[o], bytes[o + 1], bytes[o + 2], bytes[o + 3]]);
            o += 4;
            x
        };
        let rest: Vec<Vec3> = (0..v).map(|_| Vec3::new(f(), f(), f())).collect();
        let mut o2 = 20 + v * 12;
        let triangles: Vec<[u32; 3]> = (0..t)
            .map(|_| {
                let mut tri = [0u32; 3];
                for x in &mut tri {
                    *x = u(o2) as u32;
                    o2 += 4;
                }
                tri
            })
            .collect();
        if triangles.iter().flatten().any(|&i| i as usize >= v) {
            return Err(bad("a triangle index is past the vertex count"));
        }
        let mut o = o2;
        let mut f = || {
            let x = f32::from_le_bytes([bytes[o], bytes[o + 1], bytes[o + 2], bytes[o + 3]]);
            o += 4;
            x
        };
        let handles: Vec<Vec3> = (0..k).map(|_| Vec3::new(f(), f(), f())).collect();
        let weights: Vec<f32> = (0..v * k).map(|_| f()).collect();
        Ok(Self {
            rest,
            triangles,
            rig: HandleRig {
                names: (0..k).map(|h| format!("h{h:02}")).collect(),
                handles,
                weights,
                blend: None,
                chains: Vec::new(),
                skeleton_joints: Vec::new(),
                rest_turns: Vec::new(),
                twins: Vec::new(),
            },
        })
    }
}

/// Writes a cache: bodies, motions, then the index.
pub struct CacheWriter {
    dir: PathBuf,
    motions: Vec<u8>,
    frames: usize,
}

impl CacheWriter {
    pub fn new(dir: &Path) -> Result<Self> {
        std::fs::create_dir_all(dir.join("bodies")).map_err(|e| Error::Write {
            path: dir.to_path_buf(),
            source: e,
        })?;
        Ok(Self {
            dir: dir.to_path_buf(),
            motions: Vec::new(),
            frames: 0,
        })
    }

    /// Stores a body's rig; returns its path relative to the cache.
    pub fn write_body(&self, id: &str, body: &BodyRig) -> Result<String> {
        let safe: String = id
            .chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || c == '-' {
                    c
                } else {
                    '_'
                }
            })
            .collect();
        let rel = format!("bodies/{safe}.bin");
        write_atomic(&self.dir.join(&rel), &body.to_bytes())?;
        Ok(rel)
    }

    /// Appends a motion; returns its offset in frames.
    pub fn push_motion(&mut self, m: &HandleMotion) -> usize {
        let at = self.frames;
        for x in &m.data {
            self.motions.extend_from_slice(&x.to_le_bytes());
        }
        self.frames += m.frame_count();
        at
    }

    /// Computes mean/std over the training items and writes `motions.f32` and `index.json`.
    pub fn finish(self, mut index: Index) -> Result<Index> {
        let s = index.stride;
        let values: Vec<f32> = self
            .motions
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect();
        let (mut sum, mut sq, mut n) = (vec![0f64; s], vec![0f64; s], 0usize);
        for item in index.items.iter().filter(|i| i.split == Split::Train) {
            for f in 0..item.frames {
                let row = &values[(item.offset + f) * s..(item.offset + f + 1) * s];
                for (c, &x) in row.iter().enumerate() {
                    sum[c] += x as f64;
                    sq[c] += (x as f64) * (x as f64);
                }
                n += 1;
            }
        }
        let n = n.max(1) as f64;
        index.mean = sum.iter().map(|x| (x / n) as f32).collect();
        index.std = sum
            .iter()
            .zip(&sq)
            .map(|(s1, s2)| (((s2 / n) - (s1 / n).powi(2)).max(0.0).sqrt() as f32).max(STD_FLOOR))
            .collect();
        write_atomic(&self.dir.join("motions.f32"), &self.motions)?;
        let json = serde_json::to_vec_pretty(&index)
            .map_err(|e| Error::invalid("writing the cache index", e.to_string()))?;
        write_atomic(&self.dir.join("index.json"), &json)?;
        Ok(index)
    }
}

/// A cache read into memory.
pub struct Cache {
    pub dir: PathBuf,
    pub index: Index,
    motions: Vec<f32>,
}

impl Cache {
    pub fn open(dir: &Path) -> Result<Self> {
        let ipath = dir.join("index.json");
        let index: Index = serde_json::from_slice(&read_file(&ipath)?).map_err(|e| {
            Error::format(
                &ipath,
                "index",
                format!("not a dataset index: {e}; rebuild with `tapmo data build`"),
            )
        })?;
        if index.version != INDEX_VERSION {
            return Err(Error::format(
                &ipath,
                "version",
                format!(
                    "cache version {}, this build reads {INDEX_VERSION}: run `tapmo data upgrade` on it or rebuild with `tapmo data build`",
                    index.version
                ),
            ));
        }
        let mpath = dir.join("motions.f32");
        let bytes = read_file(&mpath)?;
        let motions: Vec<f32> = bytes
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect();
        let total: usize = index.items.iter().map(|i| i.frames).sum();
        if bytes.len() % 4 != 0 || motions.len() != total * index.stride {
            return Err(Error::format(
                &mpath,
                "motions",
                format!(
                    "{} values, the index describes {total} frames × {} = {}",
                    motions.len(),
                    index.stride,
                    total * index.stride
                ),
            ));
        }
        if let Some(bad) = index
            .items
            .iter()
            .find(|i| (i.offset + i.frames) * index.stride > motions.len())
        {
            return Err(Error::format(
                &ipath,
                format!("item {}", bad.id),
                "points past the end of motions.f32",
            ));
        }
        Ok(Self {
            dir: dir.to_path_buf(),
            index,
            motions,
        })
    }

    pub fn motion(&self, item: &Item) -> HandleMotion {
        let s = self.index.stride;
        HandleMotion {
            handle_count: self.index.handle_count,
            fps: self.index.fps,
            data: self.motions[item.offset * s..(item.offset + item.frames) * s].to_vec(),
        }
    }

    /// Rewrites a version-1 cache's motions with the canonical split and fresh mean/std (atomically:
    /// `motions.f32`, then `index.json`).
    pub fn upgrade(dir: &Path) -> Result<Index> {
        let ipath = dir.join("index.json");
        let mut index: Index = serde_json::from_slice(&read_file(&ipath)?)
            .map_err(|e| Error::format(&ipath, "index", e.to_string()))?;
        if index.version == INDEX_VERSION {
            return Ok(index);
        }
        index.version = INDEX_VERSION;
        let cache = Cache {
            dir: dir.to_path_buf(),
            motions: {
                let bytes = read_file(&dir.join("motions.f32"))?;
                bytes
                    .chunks_exact(4)
                    .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                    .collect()
            },
            index: index.clone(),
        };
        let mut rigs = std::collections::HashMap::new();
        for b in &index.bodies {
            rigs.insert(b.id.clone(), cache.body(&b.id)?.1.rig);
        }
        let mut writer = CacheWriter::new(dir)?;
        for item in &mut index.items {
            let rig = rigs.get(&item.body).ok_or_else(|| {
                Error::invalid("dataset cache", format!("no body '{}'", item.body))
            })?;
            let m = crate::motion::canonical::canonicalize(&cache.motion(item), rig);
            item.offset = writer.push_motion(&m);
        }
        writer.finish(index)
    }

    pub fn items(&self, split: Split) -> impl Iterator<Item = &Item> {
        self.index.items.iter().filter(move |i| i.split == split)
    }

    pub fn body(&self, id: &str) -> Result<(&BodyEntry, BodyRig)> {
        let entry = self
            .index
            .bodies
            .iter()
            .find(|b| b.id == id)
            .ok_or_else(|| Error::invalid("dataset cache", format!("no body '{id}'")))?;
        let path = self.dir.join(&entry.file);
        let rig = BodyRig::from_bytes(&path, &read_file(&path)?)?;
        Ok((entry, rig))
    }
}
