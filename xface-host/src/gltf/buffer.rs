//! The binary side of a glTF document: one buffer, its views, and typed accessors over them.

use gltf_json as json;
use json::accessor::{ComponentType, GenericComponentType, IndexComponentType, Type};
use json::validation::{Checked, USize64};
use json::{Index, Root};
use xface_plugin_api::Vec3;

/// A glTF document being built: the JSON root and the bytes of its one buffer.
#[derive(Default)]
pub(super) struct Builder {
    pub root: Root,
    pub bin: Vec<u8>,
}

impl Builder {
    /// A view of `bytes`, 4-byte aligned.
    pub(crate) fn view(
        &mut self,
        bytes: &[u8],
        target: Option<json::buffer::Target>,
    ) -> Index<json::buffer::View> {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        let offset = self.bin.len();
        self.bin.extend_from_slice(bytes);
        self.root.push(json::buffer::View {
            buffer: Index::new(0),
            byte_length: USize64::from(bytes.len()),
            byte_offset: Some(USize64::from(offset)),
            byte_stride: None,
            name: None,
            target: target.map(Checked::Valid),
            extensions: None,
            extras: Default::default(),
        })
    }

    fn accessor(
        &mut self,
        view: Option<Index<json::buffer::View>>,
        count: usize,
        component: ComponentType,
        kind: Type,
        bounds: Option<(serde_json::Value, serde_json::Value)>,
        sparse: Option<json::accessor::sparse::Sparse>,
    ) -> Index<json::Accessor> {
        let (min, max) = bounds.unzip();
        self.root.push(json::Accessor {
            buffer_view: view,
            byte_offset: view.map(|_| USize64(0)),
            count: USize64::from(count),
            component_type: Checked::Valid(GenericComponentType(component)),
            extensions: None,
            extras: Default::default(),
            type_: Checked::Valid(kind),
            min,
            max,
            name: None,
            normalized: false,
            sparse,
        })
    }

    /// Three floats per element, with their bounds (glTF asks them of positions).
    pub(crate) fn vec3s(
        &mut self,
        data: &[Vec3],
        target: Option<json::buffer::Target>,
    ) -> Index<json::Accessor> {
        let view = self.view(bytemuck::cast_slice(data), target);
        self.accessor(
            Some(view),
            data.len(),
            ComponentType::F32,
            Type::Vec3,
            Some(bounds(data.iter().copied())),
            None,
        )
    }

    /// Two floats per element.
    pub(crate) fn vec2s(&mut self, data: &[[f32; 2]]) -> Index<json::Accessor> {
        let view = self.view(
            bytemuck::cast_slice(data),
            Some(json::buffer::Target::ArrayBuffer),
        );
        self.accessor(
            Some(view),
            data.len(),
            ComponentType::F32,
            Type::Vec2,
            None,
            None,
        )
    }

    /// Four floats per element (rotations as quaternions).
    pub(crate) fn vec4s(&mut self, data: &[[f32; 4]]) -> Index<json::Accessor> {
        let view = self.view(bytemuck::cast_slice(data), None);
        self.accessor(
            Some(view),
            data.len(),
            ComponentType::F32,
            Type::Vec4,
            None,
            None,
        )
    }

    /// Floats, with their bounds when asked (animation inputs need them).
    pub(crate) fn scalars(
        &mut self,
        data: &[f32],
        with_bounds: bool,
        target: Option<json::buffer::Target>,
    ) -> Index<json::Accessor> {
        let view = self.view(bytemuck::cast_slice(data), target);
        let bounds = with_bounds.then(|| {
            let lo = data.iter().copied().fold(f32::INFINITY, f32::min);
            let hi = data.iter().copied().fold(f32::NEG_INFINITY, f32::max);
            (serde_json::json!([lo]), serde_json::json!([hi]))
        });
        self.accessor(
            Some(view),
            data.len(),
            ComponentType::F32,
            Type::Scalar,
            bounds,
            None,
        )
    }

    /// Triangle indices.
    pub(crate) fn indices(&mut self, data: &[u32]) -> Index<json::Accessor> {
        let view = self.view(
            bytemuck::cast_slice(data),
            Some(json::buffer::Target::ElementArrayBuffer),
        );
        self.accessor(
            Some(view),
            data.len(),
            ComponentType::U32,
            Type::Scalar,
            None,
            None,
        )
    }

    /// `count` three-float elements, zero but at `entries` (index ascending, value): a sparse
    /// accessor, so a morph target stores only the vertices it moves.
    pub(crate) fn sparse_vec3s(
        &mut self,
        count: usize,
        entries: &[(u32, Vec3)],
    ) -> Index<json::Accessor> {
        let indices: Vec<u32> = entries.iter().map(|&(i, _)| i).collect();
        let values: Vec<Vec3> = entries.iter().map(|&(_, v)| v).collect();
        let index_view = self.view(bytemuck::cast_slice(&indices), None);
        let value_view = self.view(bytemuck::cast_slice(&values), None);
        let sparse = json::accessor::sparse::Sparse {
            count: USize64::from(entries.len()),
            indices: json::accessor::sparse::Indices {
                buffer_view: index_view,
                byte_offset: USize64(0),
                component_type: Checked::Valid(IndexComponentType(ComponentType::U32)),
                extensions: None,
                extras: Default::default(),
            },
            values: json::accessor::sparse::Values {
                buffer_view: value_view,
                byte_offset: USize64(0),
                extensions: None,
                extras: Default::default(),
            },
            extensions: None,
            extras: Default::default(),
        };
        // The zeros the sparse values leave count in the bounds.
        let zero = (entries.len() < count).then_some([0.0; 3]);
        let bounds = bounds(values.iter().copied().chain(zero));
        self.accessor(
            None,
            count,
            ComponentType::F32,
            Type::Vec3,
            Some(bounds),
            Some(sparse),
        )
    }
}

/// Component-wise (min, max) as JSON arrays.
fn bounds(points: impl Iterator<Item = Vec3>) -> (serde_json::Value, serde_json::Value) {
    let (lo, hi) = points.fold(
        ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]),
        |(lo, hi), p| {
            (
                [lo[0].min(p[0]), lo[1].min(p[1]), lo[2].min(p[2])],
                [hi[0].max(p[0]), hi[1].max(p[1]), hi[2].max(p[2])],
            )
        },
    );
    (serde_json::json!(lo), serde_json::json!(hi))
}

/// A GLB file: the JSON chunk (padded with spaces) and the binary chunk (padded with zeros).
pub(super) fn glb(json: &[u8], bin: &[u8]) -> Vec<u8> {
    let pad = |n: usize| (4 - n % 4) % 4;
    let (json_len, bin_len) = (json.len() + pad(json.len()), bin.len() + pad(bin.len()));
    let total = 12 + 8 + json_len + 8 + bin_len;
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(json_len as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(json);
    out.extend(std::iter::repeat_n(b' ', pad(json.len())));
    out.extend_from_slice(&(bin_len as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(bin);
    out.extend(std::iter::repeat_n(0u8, pad(bin.len())));
    out
}
