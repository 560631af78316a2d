#![no_main]
//! The C API as a C program could call it: a byte string decoded into a
//! sequence of calls on sessions (any handle, any argument, stale handles
//! and NULLs included). No call may panic (RETRACE_INTERNAL_ERROR is the
//! panic boundary's status) and every frame rendered is finite.

use libfuzzer_sys::fuzz_target;
use retrace::capi::*;
use std::ffi::CString;
use std::ptr::{null, null_mut};

struct Bytes<'a>(&'a [u8]);

impl Bytes<'_> {
    fn u8(&mut self) -> u8 {
        let Some((&b, rest)) = self.0.split_first() else { return 0 };
        self.0 = rest;
        b
    }
    fn u32(&mut self) -> u32 {
        u32::from_le_bytes([self.u8(), self.u8(), self.u8(), self.u8()])
    }
    /// Mostly tame numbers, sometimes any bit pattern (NaN, infinities).
    fn f32(&mut self) -> f32 {
        match self.u8() % 4 {
            0 => f32::from_bits(self.u32()),
            _ => (self.u8() as i8) as f32 / 16.0,
        }
    }
    fn v3(&mut self) -> [f32; 3] {
        [self.f32(), self.f32(), self.f32()]
    }
    fn text(&mut self) -> CString {
        let n = (self.u8() as usize).min(self.0.len());
        let (t, rest) = self.0.split_at(n);
        self.0 = rest;
        CString::new(t.iter().map(|&b| if b == 0 { b' ' } else { b }).collect::<Vec<u8>>()).expect("no NUL")
    }
    fn name(&mut self) -> CString {
        const NAMES: [&str; 6] = ["floor", "mirror_ball", "red_ball", "blue_ball", "key", "*ball"];
        match self.u8() % 8 {
            i @ 0..6 => CString::new(NAMES[i as usize]).expect("no NUL"),
            _ => self.text(),
        }
    }
}

fn ok(status: retrace_status) {
    assert!(!matches!(status, retrace_status::RETRACE_INTERNAL_ERROR), "a call panicked");
}

fuzz_target!(|data: &[u8]| {
    let mut b = Bytes(data);
    let scene = CString::new(retrace::scene::DEFAULT_SCENE).expect("no NUL");
    let mut s: *mut retrace_session = null_mut();
    unsafe {
        ok(retrace_session_new_from_toml(scene.as_ptr(), null(), &mut s));
    }
    let mut freed: *mut retrace_session = null_mut();
    let mut stats = retrace_edit_stats::default();
    let mut calls = 0;
    while !b.0.is_empty() && calls < 24 {
        calls += 1;
        // Now and then a NULL or a freed handle instead of the live one.
        let h = match b.u8() % 16 {
            0 => null_mut(),
            1 if !freed.is_null() => freed,
            _ => s,
        };
        unsafe {
            match b.u8() % 18 {
                0 => ok(retrace_session_set_resolution(h, (b.u8() % 25) as u32, (b.u8() % 19) as u32)),
                1 => ok(retrace_session_set_epsilon(h, b.f32())),
                2 => ok(retrace_session_set_backend(h, (b.u8() % 3) as u32)),
                3 => ok(retrace_session_set_interpolate(h, (b.u8() % 3) as i32 - 1)),
                4 => ok(retrace_session_set_memory_limit(h, b.u32() as u64)),
                5 => {
                    let (e, l, u) = (b.v3(), b.v3(), b.v3());
                    ok(retrace_session_set_camera(h, e.as_ptr(), l.as_ptr(), u.as_ptr(), b.f32()))
                }
                6 => {
                    let channels = (b.u8() % 6) as u32;
                    let mut px = vec![0f32; 24 * 18 * 4];
                    let len = (b.u8() as usize * 8).min(px.len());
                    let st = retrace_session_render(h, px.as_mut_ptr(), len, channels);
                    ok(st);
                    if matches!(st, retrace_status::RETRACE_OK) {
                        assert!(px[..len].iter().all(|x| x.is_finite()), "non-finite pixels");
                    }
                }
                7 => {
                    let mut st = std::mem::zeroed::<retrace_stats>();
                    ok(retrace_session_stats(h, if b.u8() % 8 == 0 { null_mut() } else { &mut st }));
                }
                8 => ok(retrace_session_delete(h, b.name().as_ptr(), &mut stats)),
                9 => {
                    let (t, r) = (b.v3(), b.v3());
                    ok(retrace_session_move(h, b.name().as_ptr(), t.as_ptr(), r.as_ptr(), b.f32(), &mut stats))
                }
                10 => {
                    let m = retrace_material {
                        set: b.u8() as u32,
                        diffuse: b.v3(),
                        specular: b.v3(),
                        roughness: b.f32(),
                        reflect: b.v3(),
                        transmit: b.v3(),
                        ior: b.f32(),
                    };
                    ok(retrace_session_set_material(h, b.name().as_ptr(), &m, &mut stats))
                }
                11 => {
                    let l = retrace_light { set: b.u8() as u32, color: b.v3(), intensity: b.f32(), position: b.v3() };
                    ok(retrace_session_set_light(h, b.name().as_ptr(), &l, &mut stats))
                }
                12 => ok(retrace_session_move_camera(h, b.f32(), b.f32(), b.f32(), &mut stats)),
                13 => ok(retrace_session_apply_edits(h, b.text().as_ptr(), &mut stats)),
                14 => ok(retrace_session_insert(h, b.text().as_ptr(), &mut stats)),
                15 => ok(retrace_session_set_editable(h, (b.u8() % 3) as i32 - 1)),
                16 => {
                    let mut id = 0;
                    ok(retrace_session_object_id(h, b.name().as_ptr(), &mut id));
                    ok(retrace_session_delete_id(h, id ^ (b.u8() as u64 % 3), &mut stats));
                }
                _ => {
                    // A new session; the old handle is kept, stale.
                    if !freed.is_null() {
                        continue;
                    }
                    ok(retrace_session_free(s));
                    freed = s;
                    ok(retrace_session_new_from_toml(scene.as_ptr(), null(), &mut s));
                }
            }
        }
    }
    ok(retrace_session_free(s));
});
