//! Wavefront OBJ import (Java3D's `ObjectFile` loader), through the `tobj` parser: each group (`g`/`o`) and material
//! becomes a Shape3D of indexed triangles under one BranchGroup; `.mtl` materials become Appearances; `map_Kd`
//! textures are loaded.
//!
//! As `ObjectFile`: faces are triangulated; a file without normals gets them generated with a crease angle (44° by
//! default: corners whose triangles meet at a sharper angle keep separate normals); `Ns` is clamped to Java3D's
//! shininess range [1, 128]; `illum 0` turns lighting off and `illum 1` drops the specular colour; `RESIZE` centres
//! the model and scales it into [−1, 1]. Where `ObjectFile` is wrong this importer is not: the dissolve `d` is the
//! opacity (transparency = 1 − d; `ObjectFile` takes `d` as the transparency, so `d 0.9` came out nearly invisible).
//! Smoothing groups (`s`) are not read (the parser does not report them): the crease angle applies everywhere.
//!
//! Bad input (a vertex index past the vertex list, a non-finite value, a missing or unreadable file) is an
//! [`ObjError`]; a missing `.mtl` or texture is a warning on the result, as `ObjectFile` goes on without them. A
//! texture-coordinate or normal index past its list is dropped by the parser with that attribute (the group is
//! imported without texture coordinates, its normals generated). Points (`p`) and lines (`l`) are skipped, as
//! `ObjectFile` skips them.
//!
//! ```
//! use scenegraph::*;
//! use scenegraph::obj::{ObjOptions, import_obj_str};
//! let mut u = VirtualUniverse::new();
//! let obj = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\ng quad\nf 1 2 3 4\n";
//! let model = import_obj_str(&mut u, obj, None, &ObjOptions::default())?;
//! let shape = model.shapes_by_name["quad"];
//! let NodeKind::Shape3D(s) = u.node_kind(shape)? else { unreachable!() };
//! let g = u.geometry(s.geometries[0])?;
//! assert_eq!(g.indices().map(|i| i.len()), Some(6), "a quad is two triangles");
//! assert!(g.format().normals, "normals generated");
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::collections::HashMap;
use std::io::BufReader;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use glam::Vec3;

use crate::appearance::texture::Texture2D;
use crate::appearance::{Appearance, Material, TextureAttributes, TransparencyAttributes, TransparencyMode};
use crate::geometry::array::{GeometryBuilder, Primitive};
use crate::graph::VirtualUniverse;
use crate::handles::NodeId;

/// What went wrong reading an OBJ file.
#[derive(Debug, thiserror::Error)]
pub enum ObjError {
    /// The file could not be read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The system's error.
        #[source]
        source: std::io::Error,
    },
    /// The parser refused the file.
    #[error("malformed OBJ: {0}")]
    Malformed(String),
    /// A face names a vertex, normal or texture coordinate that is not in the file.
    #[error("group {group:?}: a face's {what} index {index} is past the {count} in the file")]
    IndexOutOfRange {
        /// The group.
        group: String,
        /// Which list.
        what: &'static str,
        /// The index (from 0).
        index: u32,
        /// How many there are.
        count: usize,
    },
    /// A coordinate, normal or texture coordinate is NaN or infinite.
    #[error("group {group:?}: a non-finite {what}")]
    NonFinite {
        /// The group.
        group: String,
        /// Which list.
        what: &'static str,
    },
    /// An option is out of range.
    #[error("invalid option {name}: {reason}")]
    InvalidOption {
        /// The option.
        name: &'static str,
        /// Why.
        reason: String,
    },
    /// The scene graph refused what was built (it should not; reported rather than hidden).
    #[error(transparent)]
    SceneGraph(#[from] crate::error::SceneGraphError),
}

/// How to import (Java3D `ObjectFile`'s flags and crease angle).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObjOptions {
    /// Centre the model on the origin and scale it so that its largest extent spans [−1, 1] (`RESIZE`).
    pub resize: bool,
    /// Corners whose triangles' normals differ by more than this (radians, 0 to π) get separate generated normals;
    /// used only where the file has no normals. `ObjectFile`'s default is 44°.
    pub crease_angle: f32,
}

impl Default for ObjOptions {
    fn default() -> Self {
        ObjOptions { resize: false, crease_angle: 44f32.to_radians() }
    }
}

/// An imported model: a BranchGroup (not attached) holding one Shape3D per group and material.
#[derive(Clone, Debug)]
pub struct ImportedObj {
    /// The BranchGroup.
    pub root: NodeId,
    /// The shapes by group name (a group split by material keeps its name for the first part, then `name#k`).
    pub shapes_by_name: HashMap<String, NodeId>,
    /// What was left out and why (a missing `.mtl`, a texture that would not load, an empty group).
    pub warnings: Vec<String>,
}

/// Imports an OBJ file; its `mtllib` files and textures are read relative to its folder.
pub fn import_obj_file(
    u: &mut VirtualUniverse,
    path: impl AsRef<Path>,
    options: &ObjOptions,
) -> Result<ImportedObj, ObjError> {
    let path = path.as_ref();
    let file = std::fs::File::open(path).map_err(|source| ObjError::Io { path: path.to_path_buf(), source })?;
    let base = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new(".")).to_path_buf();
    import(u, &mut BufReader::new(file), Some(&base), options)
}

/// Imports OBJ text; `base` is the folder `mtllib` files and textures are read from (`None`: none are read, each
/// named in the warnings).
pub fn import_obj_str(
    u: &mut VirtualUniverse,
    obj: &str,
    base: Option<&Path>,
    options: &ObjOptions,
) -> Result<ImportedObj, ObjError> {
    import(u, &mut obj.as_bytes(), base, options)
}

fn import(
    u: &mut VirtualUniverse,
    reader: &mut impl std::io::BufRead,
    base: Option<&Path>,
    options: &ObjOptions,
) -> Result<ImportedObj, ObjError> {
    if !(options.crease_angle.is_finite() && (0.0..=std::f32::consts::PI).contains(&options.crease_angle)) {
        return Err(ObjError::InvalidOption {
            name: "crease_angle",
            reason: format!("{} is not between 0 and π", options.crease_angle),
        });
    }
    let mut warnings = Vec::new();
    // The rest of the options exist only with parser features another crate may turn on.
    #[allow(clippy::needless_update)]
    let load = tobj::LoadOptions {
        triangulate: true,
        single_index: true,
        ignore_points: true,
        ignore_lines: true,
        ..Default::default()
    };
    let mtl_warnings = std::cell::RefCell::new(Vec::new());
    let (models, materials) = tobj::load_obj_buf(reader, &load, |p| match base {
        Some(b) => {
            let full = b.join(p);
            match std::fs::File::open(&full) {
                Ok(f) => tobj::load_mtl_buf(&mut BufReader::new(f)),
                Err(e) => {
                    mtl_warnings.borrow_mut().push(format!("material library {}: {e}", full.display()));
                    Err(tobj::LoadError::OpenFileFailed)
                }
            }
        }
        None => {
            mtl_warnings.borrow_mut().push(format!("material library {}: no folder to read it from", p.display()));
            Err(tobj::LoadError::OpenFileFailed)
        }
    })
    .map_err(|e| ObjError::Malformed(e.to_string()))?;
    warnings.extend(mtl_warnings.into_inner());
    let materials = materials.unwrap_or_else(|e| {
        warnings.push(format!("materials not loaded: {e}"));
        Vec::new()
    });

    // Check every group before building anything.
    for m in &models {
        check(m)?;
    }
    let (offset, scale) = if options.resize { resize(&models) } else { (Vec3::ZERO, 1.0) };

    let mut appearances: HashMap<usize, crate::graph::AppearanceId> = HashMap::new();
    let default_look = u.add_appearance(Appearance::new().with_material(Material::default()));
    let root = u.new_branch_group();
    let mut shapes_by_name = HashMap::new();
    for m in &models {
        let mesh = &m.mesh;
        if mesh.indices.is_empty() {
            warnings.push(format!("group {:?} has no faces", m.name));
            continue;
        }
        let coords: Vec<f32> = mesh
            .positions
            .chunks_exact(3)
            .flat_map(|p| ((Vec3::new(p[0], p[1], p[2]) + offset) * scale).to_array())
            .collect();
        // With normals in the file, its vertices as they are; otherwise the generated normals belong to corners:
        // one vertex per corner, every attribute gathered through the corner's index.
        let corner_source = (mesh.normals.len() != mesh.positions.len()).then_some(&mesh.indices);
        let per_vertex = |data: &[f32], k: usize| -> Vec<f32> {
            match corner_source {
                None => data.to_vec(),
                Some(ix) => ix.iter().flat_map(|&i| &data[k * i as usize..k * i as usize + k]).copied().collect(),
            }
        };
        let (normals, indices) = match corner_source {
            None => (mesh.normals.clone(), mesh.indices.clone()),
            Some(ix) => (generate_normals(&coords, ix, options.crease_angle), (0..ix.len() as u32).collect()),
        };
        let coords = per_vertex(&coords, 3);
        let mut b = GeometryBuilder::new(Primitive::Triangles).coordinates(coords).normals(normals).indices(indices);
        if mesh.texcoords.len() / 2 == mesh.positions.len() / 3 && !mesh.texcoords.is_empty() {
            b = b.tex_coords2(per_vertex(&mesh.texcoords, 2));
        }
        if mesh.vertex_color.len() == mesh.positions.len() && !mesh.vertex_color.is_empty() {
            b = b.colors3(per_vertex(&mesh.vertex_color, 3));
        }
        let geometry = u.add_geometry(b.build()?);
        let look = match mesh.material_id.and_then(|k| materials.get(k).map(|m| (k, m))) {
            Some((k, mat)) => match appearances.get(&k) {
                Some(&a) => a,
                None => {
                    let a = u.add_appearance(appearance(mat, base, &mut warnings));
                    appearances.insert(k, a);
                    a
                }
            },
            None => default_look,
        };
        let shape = u.new_shape(&[geometry], Some(look))?;
        u.add_child(root, shape)?;
        // Faces before any `g` are Java3D's group "default" (the parser calls them "unnamed_object").
        let mut name =
            if m.name.is_empty() || m.name == "unnamed_object" { "default".to_owned() } else { m.name.clone() };
        if shapes_by_name.contains_key(&name) {
            let mut k = 1;
            while shapes_by_name.contains_key(&format!("{name}#{k}")) {
                k += 1;
            }
            name = format!("{name}#{k}");
        }
        shapes_by_name.insert(name, shape);
    }
    Ok(ImportedObj { root, shapes_by_name, warnings })
}

/// Indices in range and values finite.
fn check(m: &tobj::Model) -> Result<(), ObjError> {
    let mesh = &m.mesh;
    let group = || m.name.clone();
    let lists: [(&'static str, &[f32], usize); 4] = [
        ("coordinate", &mesh.positions, 3),
        ("normal", &mesh.normals, 3),
        ("texture coordinate", &mesh.texcoords, 2),
        ("colour", &mesh.vertex_color, 3),
    ];
    for (what, data, _) in lists {
        if data.iter().any(|v| !v.is_finite()) {
            return Err(ObjError::NonFinite { group: group(), what });
        }
    }
    let count = mesh.positions.len() / 3;
    if let Some(&index) = mesh.indices.iter().find(|&&i| i as usize >= count) {
        return Err(ObjError::IndexOutOfRange { group: group(), what: "vertex", index, count });
    }
    Ok(())
}

/// `RESIZE`: the offset that centres every model's box on the origin and the scale that makes its largest extent 2.
fn resize(models: &[tobj::Model]) -> (Vec3, f32) {
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for p in models.iter().flat_map(|m| m.mesh.positions.chunks_exact(3)) {
        let v = Vec3::new(p[0], p[1], p[2]);
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !(lo.is_finite() && hi.is_finite()) {
        return (Vec3::ZERO, 1.0);
    }
    let half = 0.5 * (hi - lo).max_element();
    (-0.5 * (lo + hi), if half > 0.0 { 1.0 / half } else { 1.0 })
}

/// One normal per triangle corner: the unit normals of the triangles around the corner's position that lie within
/// `crease` of the corner's own triangle, summed and normalised (Java3D's NormalGenerator averages unit facet
/// normals the same way). Degenerate triangles take their neighbours' normal, or +y alone.
fn generate_normals(coords: &[f32], indices: &[u32], crease: f32) -> Vec<f32> {
    let p = |i: u32| Vec3::from_slice(&coords[3 * i as usize..3 * i as usize + 3]);
    let facets: Vec<Vec3> =
        indices.chunks_exact(3).map(|t| (p(t[1]) - p(t[0])).cross(p(t[2]) - p(t[0])).normalize_or_zero()).collect();
    // Around each position (not each vertex: the parser splits a position for each texture coordinate it has).
    let key = |i: u32| p(i).to_array().map(f32::to_bits);
    let mut around: HashMap<[u32; 3], Vec<u32>> = HashMap::new();
    for (k, &i) in indices.iter().enumerate() {
        around.entry(key(i)).or_default().push(k as u32 / 3);
    }
    let threshold = crease.cos();
    let mut out = Vec::with_capacity(3 * indices.len());
    for (k, &i) in indices.iter().enumerate() {
        let own = facets[k / 3];
        let mut sum = Vec3::ZERO;
        for &t in &around[&key(i)] {
            let f = facets[t as usize];
            // Java3D: smooth where the cosine exceeds the crease's.
            if t as usize == k / 3 || own == Vec3::ZERO || f.dot(own) > threshold {
                sum += f;
            }
        }
        out.extend(sum.try_normalize().unwrap_or(Vec3::Y).to_array());
    }
    out
}

/// An Appearance for an `.mtl` material, with Java3D `ObjectFileMaterials`' numbers.
fn appearance(m: &tobj::Material, base: Option<&Path>, warnings: &mut Vec<String>) -> Appearance {
    let rgb = |c: Option<[f32; 3]>, d: Vec3| c.map(Vec3::from).filter(|v| v.is_finite()).unwrap_or(d);
    let defaults = Material::default();
    let illum = m.illumination_model;
    let mut material = Material {
        ambient: rgb(m.ambient, defaults.ambient),
        diffuse: rgb(m.diffuse, defaults.diffuse),
        specular: rgb(m.specular, defaults.specular),
        emissive: rgb(m.emissive, defaults.emissive),
        shininess: m.shininess.filter(|s| s.is_finite()).map_or(defaults.shininess, |s| s.clamp(1.0, 128.0)),
        ..defaults
    };
    if illum == Some(1) {
        material.specular = Vec3::ZERO;
    }
    if illum == Some(0) {
        material.lighting_enable = false;
    }
    let mut a = Appearance::new().with_material(material);
    if let Some(d) = m.dissolve.filter(|d| d.is_finite() && *d < 1.0) {
        a = a.with_transparency(TransparencyAttributes {
            mode: TransparencyMode::Nicest,
            transparency: 1.0 - d.max(0.0),
        });
    }
    if let Some(file) = &m.diffuse_texture {
        match base {
            None => warnings.push(format!("material {:?}: texture {file} not read (no folder)", m.name)),
            Some(b) => {
                let path = b.join(file.trim());
                match image::open(&path) {
                    Ok(img) => match Texture2D::from_image(img.to_rgba8()) {
                        Ok(t) => a = a.with_texture(Arc::new(t), TextureAttributes::default()),
                        Err(e) => warnings.push(format!("material {:?}: texture {}: {e}", m.name, path.display())),
                    },
                    Err(e) => warnings.push(format!("material {:?}: texture {}: {e}", m.name, path.display())),
                }
            }
        }
    }
    a
}
