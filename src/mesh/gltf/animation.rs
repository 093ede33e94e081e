//! Animation clips: every channel that targets a skeleton joint, its key times and values checked, then
//! sampled at 20 fps.

use glam::{Quat, Vec3};
use gltf::animation::util::ReadOutputs;
use std::collections::HashMap;
use std::path::Path;

use super::fmt_err;
use crate::error::Result;
use crate::rig::{
    Channel, ChannelValues, Clip, FPS, Interpolation, MAX_CLIP_SECONDS, Skeleton, sample_clip,
};

pub(super) fn clips(
    path: &Path,
    doc: &gltf::Document,
    buffers: &[Vec<u8>],
    skeleton: &Skeleton,
    joint_of_node: &HashMap<usize, usize>,
) -> Result<Vec<Clip>> {
    let get = |b: gltf::Buffer| buffers.get(b.index()).map(|d| d.as_slice());
    let mut clips = Vec::new();
    for anim in doc.animations() {
        let name = anim
            .name()
            .map(str::to_string)
            .unwrap_or_else(|| format!("animation{}", anim.index()));
        let mut channels = Vec::new();
        for ch in anim.channels() {
            let Some(&joint) = joint_of_node.get(&ch.target().node().index()) else {
                continue;
            };
            let element = format!("animation '{name}' channel {}", ch.index());
            let r = ch.reader(get);
            let times: Vec<f32> = r.read_inputs().map(|i| i.collect()).unwrap_or_default();
            if times.iter().any(|t| !t.is_finite()) || times.windows(2).any(|w| w[1] < w[0]) {
                return Err(fmt_err(
                    path,
                    &element,
                    "key times must be finite and increasing",
                ));
            }
            // Sampling allocates a frame per 1/20 s from the first key to the last: a 1.5 kB file
            // keyed at −146,432 s took two minutes to bake (found by fuzzing).
            if let (Some(&first), Some(&last)) = (times.first(), times.last())
                && (first < 0.0 || last > MAX_CLIP_SECONDS)
            {
                return Err(fmt_err(
                    path,
                    &element,
                    format!(
                        "key times from {first} s to {last} s: expected times from 0 to {} hours",
                        MAX_CLIP_SECONDS / 3600.0
                    ),
                ));
            }
            let interpolation = match ch.sampler().interpolation() {
                gltf::animation::Interpolation::Step => Interpolation::Step,
                gltf::animation::Interpolation::Linear => Interpolation::Linear,
                gltf::animation::Interpolation::CubicSpline => Interpolation::CubicSpline,
            };
            let values = match r.read_outputs() {
                Some(ReadOutputs::Translations(it)) => {
                    ChannelValues::Translation(it.map(Vec3::from).collect())
                }
                Some(ReadOutputs::Scales(it)) => ChannelValues::Scale(it.map(Vec3::from).collect()),
                Some(ReadOutputs::Rotations(it)) => {
                    ChannelValues::Rotation(it.into_f32().map(Quat::from_array).collect())
                }
                _ => continue,
            };
            let count = match &values {
                ChannelValues::Translation(v) | ChannelValues::Scale(v) => v.len(),
                ChannelValues::Rotation(v) => v.len(),
            };
            if count != Channel::expected_values(interpolation, times.len()) {
                return Err(fmt_err(
                    path,
                    &element,
                    format!(
                        "{count} values for {} keys with {interpolation:?}",
                        times.len()
                    ),
                ));
            }
            channels.push(Channel {
                joint,
                times,
                values,
                interpolation,
            });
        }
        if !channels.is_empty() {
            clips.push(sample_clip(&name, skeleton, &channels, FPS));
        }
    }
    Ok(clips)
}
