//! GPU resources kept from frame to frame: one instance buffer for every draw of a frame (grown when needed, never
//! made anew per draw), and the material bind groups of the draws, reused while a draw's uniforms and texture stay
//! the same (a frame of 256 terrain chunks sharing an appearance binds one group, not 256 new ones).

use std::collections::HashMap;
use std::sync::Arc;

use scenegraph::Texture2D;

/// The instance data of a frame's draws, in one buffer.
#[derive(Default)]
pub(crate) struct InstanceArena {
    buffer: Option<wgpu::Buffer>,
}

impl InstanceArena {
    /// Writes `bytes` (every draw's instances, back to back) and returns the buffer holding them.
    pub(crate) fn upload(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, bytes: &[u8]) -> wgpu::Buffer {
        let needed = (bytes.len() as u64).max(wgpu::COPY_BUFFER_ALIGNMENT);
        if self.buffer.as_ref().is_none_or(|b| b.size() < needed) {
            self.buffer = Some(device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("instances"),
                size: needed.next_power_of_two(),
                usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }));
        }
        let buffer = self.buffer.clone().expect("made above");
        if !bytes.is_empty() {
            queue.write_buffer(&buffer, 0, bytes);
        }
        buffer
    }
}

/// A draw's material bind group, by its uniform bytes and texture.
struct Entry {
    group: wgpu::BindGroup,
    /// Held so that the texture's address (part of the key) cannot be reused while the entry lives.
    _texture: Option<Arc<Texture2D>>,
    last_frame: u64,
}

/// Material bind groups kept while their draws keep coming (dropped two frames after their last use).
#[derive(Default)]
pub(crate) struct GroupCache {
    entries: HashMap<(Vec<u8>, usize), Entry>,
    frame: u64,
}

impl GroupCache {
    /// The group for `object` (its uniform bytes) and `texture`, made by `make` when there is none.
    pub(crate) fn get(
        &mut self,
        object: &[u8],
        texture: Option<&Arc<Texture2D>>,
        make: impl FnOnce() -> wgpu::BindGroup,
    ) -> wgpu::BindGroup {
        let key = (object.to_vec(), texture.map_or(0, |t| Arc::as_ptr(t) as usize));
        let frame = self.frame;
        let e = self.entries.entry(key).or_insert_with(|| Entry {
            group: make(),
            _texture: texture.cloned(),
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
