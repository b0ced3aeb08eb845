//! Textures and samplers on the GPU, shared by every appearance that holds the same `Arc<Texture2D>`.

use std::collections::HashMap;
use std::sync::Arc;

use scenegraph::Texture2D;
use scenegraph::appearance::{BoundaryMode, Filter};

const FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;

type SamplerKey = (BoundaryMode, BoundaryMode, Filter, Filter, bool);

/// Uploaded textures (keyed by the `Arc`'s address, which the cache keeps alive) and samplers by their settings.
pub(crate) struct TextureCache {
    textures: HashMap<usize, (Arc<Texture2D>, wgpu::TextureView, usize)>,
    samplers: HashMap<SamplerKey, wgpu::Sampler>,
    /// A 1×1 white texture bound where a shape has none.
    pub white: wgpu::TextureView,
}

impl TextureCache {
    pub fn new(device: &wgpu::Device, queue: &wgpu::Queue) -> Self {
        let white = image::RgbaImage::from_pixel(1, 1, image::Rgba([255; 4]));
        let white = upload(device, queue, &[white]);
        Self { textures: HashMap::new(), samplers: HashMap::new(), white }
    }

    /// The view of a texture, uploading it (with its mipmaps when asked for) the first time; returns the bytes
    /// uploaded.
    pub fn view(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        t: &Arc<Texture2D>,
    ) -> (wgpu::TextureView, usize) {
        let key = Arc::as_ptr(t) as usize;
        if let Some((_, v, _)) = self.textures.get(&key) {
            return (v.clone(), 0);
        }
        let levels = if t.mipmaps { mip_chain(t.image()) } else { vec![t.image().clone()] };
        let bytes = levels.iter().map(|l| l.as_raw().len()).sum();
        let view = upload(device, queue, &levels);
        self.textures.insert(key, (t.clone(), view.clone(), bytes));
        (view, bytes)
    }

    /// The bytes of the textures held (mipmaps included).
    pub fn bytes(&self) -> usize {
        self.textures.values().map(|t| t.2).sum()
    }

    /// The sampler for a texture's boundary and filter settings (clamped linear for none).
    pub fn sampler(&mut self, device: &wgpu::Device, t: Option<&Texture2D>) -> wgpu::Sampler {
        let key = t.map_or((BoundaryMode::Clamp, BoundaryMode::Clamp, Filter::Linear, Filter::Linear, false), |t| {
            (t.boundary_s, t.boundary_t, t.mag_filter, t.min_filter, t.mipmaps)
        });
        self.samplers
            .entry(key)
            .or_insert_with(|| {
                let address = |b| match b {
                    BoundaryMode::Wrap => wgpu::AddressMode::Repeat,
                    BoundaryMode::Clamp => wgpu::AddressMode::ClampToEdge,
                };
                let filter = |f| match f {
                    Filter::Nearest => wgpu::FilterMode::Nearest,
                    Filter::Linear => wgpu::FilterMode::Linear,
                };
                device.create_sampler(&wgpu::SamplerDescriptor {
                    label: Some("texture"),
                    address_mode_u: address(key.0),
                    address_mode_v: address(key.1),
                    mag_filter: filter(key.2),
                    min_filter: filter(key.3),
                    mipmap_filter: if key.4 { wgpu::MipmapFilterMode::Linear } else { wgpu::MipmapFilterMode::Nearest },
                    ..Default::default()
                })
            })
            .clone()
    }

    /// Forgets textures no appearance holds any more.
    pub fn prune(&mut self) {
        self.textures.retain(|_, (t, _, _)| Arc::strong_count(t) > 1);
    }
}

/// The image and its halvings down to 1×1.
fn mip_chain(image: &image::RgbaImage) -> Vec<image::RgbaImage> {
    let mut levels = vec![image.clone()];
    while let Some(last) = levels.last()
        && (last.width() > 1 || last.height() > 1)
    {
        let (w, h) = ((last.width() / 2).max(1), (last.height() / 2).max(1));
        levels.push(image::imageops::resize(last, w, h, image::imageops::FilterType::Triangle));
    }
    levels
}

/// A texture holding `levels` (level 0 first).
fn upload(device: &wgpu::Device, queue: &wgpu::Queue, levels: &[image::RgbaImage]) -> wgpu::TextureView {
    let (w, h) = levels[0].dimensions();
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("texture"),
        size: wgpu::Extent3d { width: w, height: h, depth_or_array_layers: 1 },
        mip_level_count: levels.len() as u32,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: FORMAT,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    for (level, img) in levels.iter().enumerate() {
        queue.write_texture(
            wgpu::TexelCopyTextureInfo {
                texture: &texture,
                mip_level: level as u32,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            img.as_raw(),
            wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(4 * img.width()), rows_per_image: None },
            wgpu::Extent3d { width: img.width(), height: img.height(), depth_or_array_layers: 1 },
        );
    }
    texture.create_view(&Default::default())
}
