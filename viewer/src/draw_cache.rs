//! GPU resources kept from frame to frame: buffers of every draw's data of a frame (its instances; its uniforms, bound
//! at dynamic offsets), grown when needed, never made anew per draw, and written only where their bytes changed;
//! and the texture bind groups of the draws, reused while draws keep using their texture.

use std::collections::HashMap;
use std::sync::Arc;

use scenegraph::Texture2D;

/// A buffer of a frame's data for every draw, written where it differs from the last frame's.
pub(crate) struct DiffBuffer {
    label: &'static str,
    usage: wgpu::BufferUsages,
    buffer: Option<wgpu::Buffer>,
    /// What the buffer holds (from its start), to write only the blocks that change.
    held: Vec<u8>,
}

/// The buffers are compared and written in blocks of this many bytes.
const BLOCK: usize = 4096;

impl DiffBuffer {
    /// An empty buffer for `usage` (copies into it are added).
    pub(crate) fn new(label: &'static str, usage: wgpu::BufferUsages) -> Self {
        Self { label, usage, buffer: None, held: Vec::new() }
    }

    /// Writes `bytes` (every draw's data, back to back) where they differ from what the buffer holds, and returns
    /// the buffer, how many bytes were written (0 for a frame whose data did not change), and whether the buffer
    /// is a new one (bind groups of the old one must be made again).
    pub(crate) fn upload(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        bytes: &[u8],
    ) -> (wgpu::Buffer, usize, bool) {
        let needed = (bytes.len() as u64).max(wgpu::COPY_BUFFER_ALIGNMENT);
        let remade = self.buffer.as_ref().is_none_or(|b| b.size() < needed);
        if remade {
            self.buffer = Some(device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(self.label),
                size: needed.next_power_of_two(),
                usage: self.usage | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }));
            self.held.clear();
        }
        let buffer = self.buffer.clone().expect("made above");
        let mut written = 0;
        for run in changed_runs(&self.held, bytes) {
            // Runs start on a block boundary and end on one or at the end: the data is whole 4-byte words, so
            // offsets and sizes keep wgpu's 4-byte copy alignment.
            queue.write_buffer(&buffer, run.start as u64, &bytes[run.clone()]);
            written += run.len();
        }
        self.held.clear();
        self.held.extend_from_slice(bytes);
        (buffer, written, remade)
    }
}

/// The byte ranges, block by block and merged when adjacent, where `new` differs from `old` (or reaches past it).
fn changed_runs(old: &[u8], new: &[u8]) -> Vec<std::ops::Range<usize>> {
    let mut runs: Vec<std::ops::Range<usize>> = Vec::new();
    for start in (0..new.len()).step_by(BLOCK) {
        let end = (start + BLOCK).min(new.len());
        if old.get(start..end) == Some(&new[start..end]) {
            continue;
        }
        match runs.last_mut() {
            Some(r) if r.end == start => r.end = end,
            _ => runs.push(start..end),
        }
    }
    runs
}

/// A texture's bind group (with its normal map's).
struct Entry {
    group: wgpu::BindGroup,
    /// Held so that the textures' addresses (the key) cannot be reused while the entry lives.
    _textures: [Option<Arc<Texture2D>>; 2],
    last_frame: u64,
}

/// Texture bind groups kept while their draws keep coming (dropped two frames after their last use).
#[derive(Default)]
pub(crate) struct TextureGroups {
    entries: HashMap<(usize, usize), Entry>,
    frame: u64,
}

impl TextureGroups {
    /// The group for `texture` and `normal_map` (`None`: the white texel), made by `make` when there is none.
    pub(crate) fn get(
        &mut self,
        texture: Option<&Arc<Texture2D>>,
        normal_map: Option<&Arc<Texture2D>>,
        make: impl FnOnce() -> wgpu::BindGroup,
    ) -> wgpu::BindGroup {
        let address = |t: Option<&Arc<Texture2D>>| t.map_or(0, |t| Arc::as_ptr(t) as usize);
        let key = (address(texture), address(normal_map));
        let frame = self.frame;
        let e = self.entries.entry(key).or_insert_with(|| Entry {
            group: make(),
            _textures: [texture.cloned(), normal_map.cloned()],
            last_frame: frame,
        });
        e.last_frame = frame;
        e.group.clone()
    }

    /// Ends a frame: groups unused for two frames go.
    pub(crate) fn end_frame(&mut self) {
        let frame = self.frame;
        self.entries.retain(|_, e| e.last_frame + 2 > frame);
        self.frame += 1;
    }

    /// How many groups are kept (for tests).
    pub(crate) fn len(&self) -> usize {
        self.entries.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_changed_blocks_are_written() {
        let old = vec![1u8; 3 * BLOCK + 100];
        assert!(changed_runs(&old, &old).is_empty(), "nothing changed, nothing written");
        let mut new = old.clone();
        new[BLOCK + 5] = 2;
        new[2 * BLOCK + 7] = 2;
        assert_eq!(changed_runs(&old, &new), vec![BLOCK..3 * BLOCK], "two adjacent blocks in one write");
        new.extend_from_slice(&[3u8; 60]);
        assert_eq!(changed_runs(&old, &new), vec![BLOCK..3 * BLOCK + 160], "the grown tail joins the run");
        assert_eq!(changed_runs(&[], &new), vec![0..new.len()], "a new buffer is written whole");
    }
}
