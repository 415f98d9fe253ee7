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
    /// Zeroed ahead of what is written (padding stays zero); `len` bytes are written.
    bytes: Vec<u8>,
    len: usize,
}

impl BinBuilder {
    /// A builder that reserves `capacity` zeroed bytes at once, so a large buffer is not
    /// grown by doubling (which would briefly hold it three times) nor cleared on one thread:
    /// a large zeroed allocation takes fresh pages, which the threads writing the views
    /// then fault in side by side.
    pub(super) fn with_capacity(buffer: Index<json::Buffer>, capacity: usize) -> Self {
        BinBuilder { buffer, bytes: vec![0; capacity], len: 0 }
    }

    /// Appends `data` at a 4-byte boundary and adds its view.
    pub(super) fn view(
        &mut self,
        root: &mut json::Root,
        data: &[u8],
        target: Option<json::buffer::Target>,
        stride: Option<usize>,
    ) -> Index<json::buffer::View> {
        self.view_of(root, target, stride, data.len(), |out| out.copy_from_slice(data))
    }

    /// Appends little-endian floats, and adds their view.
    pub(super) fn floats(
        &mut self,
        root: &mut json::Root,
        values: &[f32],
        target: Option<json::buffer::Target>,
    ) -> Index<json::buffer::View> {
        self.view_of(root, target, None, 4 * values.len(), |out| put_floats(out, values))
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
        self.view_of(root, target, None, items.len() * size, |bytes| {
            bytes.par_chunks_mut(RUN * size).zip(items.par_chunks(RUN)).for_each(|(out, items)| {
                for (out, item) in out.chunks_exact_mut(size).zip(items) {
                    write(item, out);
                }
            });
        })
    }

    /// Adds the view of `length` bytes at the next 4-byte boundary, which `write` fills.
    fn view_of(
        &mut self,
        root: &mut json::Root,
        target: Option<json::buffer::Target>,
        stride: Option<usize>,
        length: usize,
        write: impl FnOnce(&mut [u8]),
    ) -> Index<json::buffer::View> {
        let offset = self.len.next_multiple_of(4);
        if self.bytes.len() < offset + length {
            self.bytes.resize(offset + length, 0);
        }
        write(&mut self.bytes[offset..offset + length]);
        self.len = offset + length;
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
        let len = self.len.next_multiple_of(4);
        self.bytes.resize(len, 0);
        root.buffers[self.buffer.value()].byte_length = USize64::from(len);
        self.bytes
    }
}
