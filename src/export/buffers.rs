//! The binary chunk: byte runs appended 4-byte aligned, each with its buffer view.

use gltf_json as json;
use json::validation::{Checked::Valid, USize64};
use json::Index;
use rayon::prelude::*;

/// Writes `values` into `out` as little-endian floats, side by side.
pub(super) fn put_floats(out: &mut [u8], values: &[f32]) {
    for (out, v) in out.chunks_exact_mut(4).zip(values) {
        out.copy_from_slice(&v.to_le_bytes());
    }
}

/// Collects the bytes of one buffer.
pub(super) struct BinBuilder {
    buffer: Index<json::Buffer>,
    bytes: Vec<u8>,
}

impl BinBuilder {
    /// A builder that reserves `capacity` bytes, so a large buffer is not grown by
    /// doubling (which would briefly hold it three times).
    pub(super) fn with_capacity(buffer: Index<json::Buffer>, capacity: usize) -> Self {
        BinBuilder { buffer, bytes: Vec::with_capacity(capacity) }
    }

    /// Appends `data` at a 4-byte boundary and adds its view.
    pub(super) fn view(
        &mut self,
        root: &mut json::Root,
        data: Vec<u8>,
        target: Option<json::buffer::Target>,
        stride: Option<usize>,
    ) -> Index<json::buffer::View> {
        self.view_of(root, target, stride, |bytes| bytes.extend_from_slice(&data))
    }

    /// Appends little-endian floats without an intermediate copy, and adds their view.
    pub(super) fn floats(
        &mut self,
        root: &mut json::Root,
        values: impl Iterator<Item = f32>,
        target: Option<json::buffer::Target>,
    ) -> Index<json::buffer::View> {
        self.view_of(root, target, None, |bytes| {
            for v in values {
                bytes.extend_from_slice(&v.to_le_bytes());
            }
        })
    }

    /// Appends `size` bytes for each of `items`, each written by `write` into its own bytes,
    /// on all threads side by side, and adds their view.
    pub(super) fn each<T: Sync>(
        &mut self,
        root: &mut json::Root,
        items: &[T],
        size: usize,
        target: Option<json::buffer::Target>,
        write: impl Fn(&T, &mut [u8]) + Sync,
    ) -> Index<json::buffer::View> {
        // Runs of items per task: a few tasks per thread, each writing a run of bytes.
        const RUN: usize = 1 << 14;
        self.view_of(root, target, None, |bytes| {
            let start = bytes.len();
            bytes.resize(start + items.len() * size, 0);
            bytes[start..].par_chunks_mut(RUN * size).zip(items.par_chunks(RUN)).for_each(|(out, items)| {
                for (out, item) in out.chunks_exact_mut(size).zip(items) {
                    write(item, out);
                }
            });
        })
    }

    fn view_of(
        &mut self,
        root: &mut json::Root,
        target: Option<json::buffer::Target>,
        stride: Option<usize>,
        write: impl FnOnce(&mut Vec<u8>),
    ) -> Index<json::buffer::View> {
        while self.bytes.len() % 4 != 0 {
            self.bytes.push(0);
        }
        let offset = self.bytes.len();
        write(&mut self.bytes);
        let length = self.bytes.len() - offset;
        root.push(json::buffer::View {
            buffer: self.buffer,
            byte_length: USize64::from(length),
            byte_offset: Some(USize64::from(offset)),
            byte_stride: stride.map(json::buffer::Stride),
            name: None,
            target: target.map(Valid),
            extensions: None,
            extras: Default::default(),
        })
    }

    /// The finished bytes, padded to 4; sets the buffer's length.
    pub(super) fn finish(mut self, root: &mut json::Root) -> Vec<u8> {
        while self.bytes.len() % 4 != 0 {
            self.bytes.push(0);
        }
        root.buffers[self.buffer.value()].byte_length = USize64::from(self.bytes.len());
        self.bytes
    }
}
