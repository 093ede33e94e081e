//! The binary chunk of a GLB and its views/accessors, and the container itself.

use serde_json::{Value, json};

#[derive(Default)]
pub struct BinWriter {
    data: Vec<u8>,
    views: Vec<Value>,
}

impl BinWriter {
    /// Appends bytes (4-byte aligned) as a new buffer view; returns its index.
    pub fn view(&mut self, bytes: &[u8], target: Option<u32>) -> usize {
        while !self.data.len().is_multiple_of(4) {
            self.data.push(0);
        }
        let mut v =
            json!({ "buffer": 0, "byteOffset": self.data.len(), "byteLength": bytes.len() });
        if let Some(t) = target {
            v["target"] = json!(t);
        }
        self.data.extend_from_slice(bytes);
        self.views.push(v);
        self.views.len() - 1
    }

    pub fn accessor_f32(
        &mut self,
        accessors: &mut Vec<Value>,
        values: &[f32],
        ty: &str,
        min_max: Option<(Vec<f32>, Vec<f32>)>,
        target: Option<u32>,
    ) -> usize {
        let comps = components(ty);
        let view = self.view(bytemuck::cast_slice(values), target);
        let mut a = json!({ "bufferView": view, "componentType": 5126, "count": values.len() / comps, "type": ty });
        if let Some((lo, hi)) = min_max {
            a["min"] = json!(lo);
            a["max"] = json!(hi);
        }
        accessors.push(a);
        accessors.len() - 1
    }

    pub fn accessor_raw(
        &mut self,
        accessors: &mut Vec<Value>,
        bytes: &[u8],
        component_type: u32,
        ty: &str,
        count: usize,
        target: Option<u32>,
    ) -> usize {
        let view = self.view(bytes, target);
        accessors.push(json!({ "bufferView": view, "componentType": component_type, "count": count, "type": ty }));
        accessors.len() - 1
    }

    /// The GLB container: header, JSON chunk (space-padded), BIN chunk (zero-padded).
    pub fn finish(mut self, mut root: Value) -> Vec<u8> {
        while !self.data.len().is_multiple_of(4) {
            self.data.push(0);
        }
        root["bufferViews"] = json!(self.views);
        root["buffers"] = json!([{ "byteLength": self.data.len() }]);
        let mut json_bytes = serde_json::to_vec(&root).unwrap_or_default();
        while !json_bytes.len().is_multiple_of(4) {
            json_bytes.push(b' ');
        }
        let total = 12 + 8 + json_bytes.len() + 8 + self.data.len();
        let mut out = Vec::with_capacity(total);
        out.extend(b"glTF");
        out.extend(2u32.to_le_bytes());
        out.extend((total as u32).to_le_bytes());
        out.extend((json_bytes.len() as u32).to_le_bytes());
        out.extend(b"JSON");
        out.extend(json_bytes);
        out.extend((self.data.len() as u32).to_le_bytes());
        out.extend(b"BIN\0");
        out.extend(self.data);
        out
    }
}

fn components(ty: &str) -> usize {
    match ty {
        "SCALAR" => 1,
        "VEC2" => 2,
        "VEC3" => 3,
        "VEC4" => 4,
        "MAT4" => 16,
        _ => 1,
    }
}
