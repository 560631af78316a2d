//! # retrace
//!
//! An incremental Whitted ray tracer for scene editing, after Bala, Dorsey
//! and Teller, "Interactive Ray-Traced Scene Editing Using Ray Segment
//! Trees" (1999) and "Radiance Interpolants for Accelerated Bounded-Error
//! Ray Tracing" (ACM TOG 1999). Design notes: `shared/DESIGN.md`.
//!
//! Layers, each calling only those above it:
//! - [`math`], [`geometry`]: rays, boxes, transforms; the primitives
//!   (sphere, box, cylinder, cone, disk, polygon, mesh) and CSG.
//! - [`scene`]: TOML and NFF scenes, validated at load.
//! - [`accel`]: closest-hit and any-hit queries, Embree (via [`ffi`]) or a
//!   pure-Rust BVH, behind one trait.
//! - [`trace`]: the base Whitted tracer with Ward shading and ray trees.
//! - [`render`]: frames across all cores; [`compare`]: image error.
//! - [`io`]: images through OpenImageIO or the `image` crate.
//! - [`interp`]: radiance interpolants — line space and its tiles,
//!   linetrees, the error predicate (shafts in `interp::shaft`, the
//!   interval bound in `interp::bound`) and the interpolating renderer;
//!   [`bench`]: time against error.
//! - [`session`]: a scene with its settings and interpolants, as the C API
//!   ([`capi`]) holds it; edits will land there.
//!
//! ```
//! use retrace::{accel, render, scene::Scene};
//! let scene = Scene::default_scene();
//! let accel = accel::build(&scene, accel::Backend::Bvh).unwrap();
//! let opts = render::RenderOptions::new(32, 24, 1);
//! let (frame, stats) = render::render(&scene, accel.as_ref(), &opts);
//! assert_eq!(frame.rgb.len(), 32 * 24);
//! assert_eq!(stats.rays.primary, 32 * 24);
//! ```
#![deny(unsafe_code)]

pub mod accel;
pub mod bench;
pub mod capi;
pub mod compare;
#[cfg(feature = "embree")]
pub mod ffi;
pub mod geometry;
pub mod interp;
pub mod io;
pub mod math;
pub mod render;
pub mod rst;
pub mod scene;
pub mod session;
pub mod testing;
pub mod trace;
