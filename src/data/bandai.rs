//! The Bandai Namco Research motion datasets, read straight from their `.tar.xz` archives: BVH takes
//! (22 joints, 30 fps, centimetres) with content × style labels (`data/<take>.json` holds
//! `{"content": i, "style": j}`, indices into `cfg/content_label.txt` and `cfg/style_label.txt`).

use std::collections::BTreeMap;
use std::io::Read;
use std::path::Path;

use crate::error::{Error, Result};
use crate::rig::bvh::{BvhUnits, parse_bvh};
use crate::rig::{Clip, FPS, Skeleton};

/// One labelled take, resampled to 20 fps, in metres.
#[derive(Clone, Debug)]
pub struct Take {
    /// The file stem, e.g. `dataset-2_walk-turn-left_elderly_003`.
    pub id: String,
    /// `dataset-1` or `dataset-2`.
    pub dataset: String,
    /// Content label without the dataset prefix, e.g. `walk-turn-left`.
    pub content: String,
    /// Style label without the dataset prefix, e.g. `elderly`.
    pub style: String,
    pub skeleton: Skeleton,
    pub clip: Clip,
}

#[derive(Default, serde::Deserialize)]
struct Labels {
    content: usize,
    style: usize,
}

/// What [`read_archive`] found besides the takes.
#[derive(Clone, Debug, Default)]
pub struct ArchiveReport {
    /// Takes without a label file, or with labels out of range: skipped.
    pub unlabelled: Vec<String>,
}

/// Reads every labelled take of one archive (`.tar.xz`, or an already extracted folder with the same layout).
pub fn read_archive(path: &Path) -> Result<(Vec<Take>, ArchiveReport)> {
    let mut bvh: BTreeMap<String, (Skeleton, Clip)> = BTreeMap::new();
    let mut labels: BTreeMap<String, Labels> = BTreeMap::new();
    let mut contents: Option<Vec<String>> = None;
    let mut styles: Option<Vec<String>> = None;
    let mut entry = |name: &str, bytes: Vec<u8>| -> Result<()> {
        let inner = Path::new(name);
        let file = inner
            .file_name()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let stem = inner
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let element = path.join(inner);
        match (inner.extension().and_then(|e| e.to_str()), file.as_str()) {
            (_, "content_label.txt") => contents = Some(label_lines(&bytes)),
            (_, "style_label.txt") => styles = Some(label_lines(&bytes)),
            (Some("json"), _) => {
                let l: Labels = serde_json::from_slice(&bytes).map_err(|e| {
                    Error::format(
                        &element,
                        "labels",
                        format!("expected {{\"content\": i, \"style\": j}}: {e}"),
                    )
                })?;
                labels.insert(stem, l);
            }
            (Some("bvh"), _) => {
                let text = std::str::from_utf8(&bytes)
                    .map_err(|e| Error::format(&element, "text", format!("not UTF-8: {e}")))?;
                let b = parse_bvh(&element, text, BvhUnits::Auto)?;
                bvh.insert(stem, (b.skeleton, b.clip.resample(FPS)));
            }
            _ => {}
        }
        Ok(())
    };
    if path.is_dir() {
        walk_dir(path, path, &mut entry)?;
    } else {
        let file = std::fs::File::open(path).map_err(|e| Error::read(path, e))?;
        let xz = liblzma::read::XzDecoder::new(std::io::BufReader::new(file));
        let mut archive = tar::Archive::new(xz);
        let bad = |e: std::io::Error| Error::format(path, "archive", format!("not a .tar.xz: {e}"));
        for e in archive.entries().map_err(bad)? {
            let mut e = e.map_err(bad)?;
            if !e.header().entry_type().is_file() {
                continue;
            }
            let name = e.path().map_err(bad)?.to_string_lossy().into_owned();
            let mut bytes = Vec::with_capacity(e.size() as usize);
            e.read_to_end(&mut bytes).map_err(bad)?;
            entry(&name, bytes)?;
        }
    }
    let contents = contents
        .ok_or_else(|| Error::format(path, "cfg/content_label.txt", "missing from the archive"))?;
    let styles = styles
        .ok_or_else(|| Error::format(path, "cfg/style_label.txt", "missing from the archive"))?;
    let mut report = ArchiveReport::default();
    let mut takes = Vec::new();
    for (id, (skeleton, clip)) in bvh {
        let Some((content, style)) = labels
            .get(&id)
            .and_then(|l| Some((contents.get(l.content)?, styles.get(l.style)?)))
        else {
            report.unlabelled.push(id);
            continue;
        };
        let dataset = id.split('_').next().unwrap_or("").to_string();
        takes.push(Take {
            content: strip_prefix(content).to_string(),
            style: strip_prefix(style).to_string(),
            dataset,
            id,
            skeleton,
            clip,
        });
    }
    Ok((takes, report))
}

fn label_lines(bytes: &[u8]) -> Vec<String> {
    String::from_utf8_lossy(bytes)
        .lines()
        .map(|l| l.trim().to_string())
        .filter(|l| !l.is_empty())
        .collect()
}

/// `dataset-2_walk-turn-left` → `walk-turn-left`.
fn strip_prefix(label: &str) -> &str {
    match label.split_once('_') {
        Some((d, rest)) if d.starts_with("dataset-") => rest,
        _ => label,
    }
}

fn walk_dir(
    root: &Path,
    dir: &Path,
    entry: &mut impl FnMut(&str, Vec<u8>) -> Result<()>,
) -> Result<()> {
    let mut items: Vec<_> = std::fs::read_dir(dir)
        .map_err(|e| Error::read(dir, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .collect();
    items.sort();
    for p in items {
        if p.is_dir() {
            walk_dir(root, &p, entry)?;
        } else {
            let rel = p
                .strip_prefix(root)
                .unwrap_or(&p)
                .to_string_lossy()
                .into_owned();
            entry(&rel, crate::error::read_file(&p)?)?;
        }
    }
    Ok(())
}

/// The standing take whose first frame is the template bodies' bind pose.
pub const REFERENCE_TAKE: &str = "dataset-2_raise-up-both-hands_normal_001";

/// The [`REFERENCE_TAKE`] among `takes`, else the first one.
pub fn reference_take<'a>(takes: impl IntoIterator<Item = &'a Take>) -> Option<&'a Take> {
    let mut first = None;
    for t in takes {
        if t.id == REFERENCE_TAKE {
            return Some(t);
        }
        first.get_or_insert(t);
    }
    first
}

/// Every labelled take of the archives under `data`, with the reference take whose first frame poses the
/// template bodies ([`REFERENCE_TAKE`], else the first take).
pub fn takes_and_reference(data: &Path) -> Result<(Vec<Take>, Take)> {
    let mut takes = Vec::new();
    for path in archives(data) {
        takes.extend(read_archive(&path)?.0);
    }
    let reference = reference_take(&takes).cloned().ok_or_else(|| {
        Error::invalid(
            data.join("bandai").display().to_string(),
            "no labelled Bandai takes (expected Bandai-Namco-Research-Motiondataset-1/2.tar.xz)",
        )
    })?;
    Ok((takes, reference))
}

/// The archives of `data/bandai`, in order.
pub fn archives(data: &Path) -> Vec<std::path::PathBuf> {
    ["1", "2"]
        .iter()
        .map(|n| {
            data.join("bandai")
                .join(format!("Bandai-Namco-Research-Motiondataset-{n}.tar.xz"))
        })
        .filter(|p| p.exists())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_lose_their_dataset_prefix() {
        assert_eq!(strip_prefix("dataset-2_walk-turn-left"), "walk-turn-left");
        assert_eq!(strip_prefix("dataset-1_not-confident"), "not-confident");
        assert_eq!(strip_prefix("elderly"), "elderly");
    }
}
