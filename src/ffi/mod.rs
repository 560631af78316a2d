//! The foreign libraries, behind safe types: Embree through the C shim in
//! `ffi/embree_shim.{h,cpp}` (bindings by bindgen). All `unsafe` of the
//! crate lives here and in `capi`.
#![allow(unsafe_code)]

pub mod embree;

#[allow(non_camel_case_types, non_upper_case_globals, dead_code, clippy::all)]
mod sys {
    include!(concat!(env!("OUT_DIR"), "/embree_shim.rs"));
}
