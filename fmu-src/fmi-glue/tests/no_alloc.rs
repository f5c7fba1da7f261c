#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
//! The good path of a master's every step allocates nothing: the sets, gets and steps of every
//! type through the FMI 2.0 and FMI 3.0 entry points (an input clamped into its range, an
//! Enumeration through fmi2SetInteger and fmi3SetInt64, the independent variable read with the
//! others), counted by a global allocator on this test's thread. A refusal may allocate (its
//! message): one is made to show that the counter sees what it should.

use fmi_glue::decl::{Boolean, EnumType, Enumeration, Integer, Real};
use fmi_glue::export as x;
use fmi_glue::export3 as x3;
use fmi_glue::ffi::*;
use fmi_glue::*;
use serde::{Deserialize, Serialize};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::ffi::CString;
use std::ptr::{null, null_mut};

/// Counts the allocations of the thread that switched counting on.
struct Counting;

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        // (try_with: a thread's locals may be gone while it ends)
        if COUNTING.try_with(Cell::get).unwrap_or(false) {
            let _ = COUNT.try_with(|c| c.set(c.get() + 1));
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if COUNTING.try_with(Cell::get).unwrap_or(false) {
            let _ = COUNT.try_with(|c| c.set(c.get() + 1));
        }
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

/// The allocations `f` makes on this thread.
fn allocations(f: impl FnOnce()) -> usize {
    COUNT.with(|c| c.set(0));
    COUNTING.with(|c| c.set(true));
    f();
    COUNTING.with(|c| c.set(false));
    COUNT.with(Cell::get)
}

static GEAR: EnumType = EnumType { name: "Gear", description: "", items: &[("low", 1, ""), ("high", 2, "")] };

fmi_glue::model! {
    /// One input of each type, a tunable Enumeration and outputs.
    Steps { events: "none", experiment: (0.0, 1.0, 0.1) }
    /// a Real input with a range
    u: Real::input(0.0).range(-1.0, 1.0);
    /// a second Real input
    w: Real::input(0.0);
    /// an Integer input
    n: Integer::input(0);
    /// a Boolean input
    b: Boolean::input(false);
    /// an Enumeration that FMI 2.0 declares an Integer
    gear: Enumeration::parameter(&GEAR, 1).tunable().fmi2_integer();
    /// the integral of u + w
    y: Real::output().depends(&[]);
    /// n + gear
    m: Integer::output().depends(&[n]);
    /// not b
    nb: Boolean::output().depends(&[b]);
}

#[derive(Clone, Serialize, Deserialize)]
struct Steps {
    u: f64,
    w: f64,
    n: i32,
    b: bool,
    gear: i32,
    y: f64,
}

impl Model for Steps {
    const INFO: &'static ModelInfo = &MODEL_INFO;
    fn new(_: Option<&std::path::Path>) -> Result<Self, String> {
        Ok(Steps { u: 0.0, w: 0.0, n: 0, b: false, gear: 1, y: 0.0 })
    }
    fn get_real(&self, r: u32) -> Option<f64> {
        Some(match r {
            vr::u => self.u,
            vr::w => self.w,
            vr::y => self.y,
            _ => return None,
        })
    }
    fn set_real(&mut self, r: u32, x: f64) -> bool {
        match r {
            vr::u => self.u = x,
            vr::w => self.w = x,
            _ => return false,
        }
        true
    }
    fn get_integer(&self, r: u32) -> Option<i32> {
        Some(match r {
            vr::n => self.n,
            vr::gear => self.gear,
            vr::m => self.n + self.gear,
            _ => return None,
        })
    }
    fn set_integer(&mut self, r: u32, x: i32) -> bool {
        match r {
            vr::n => self.n = x,
            vr::gear => self.gear = x,
            _ => return false,
        }
        true
    }
    fn get_boolean(&self, r: u32) -> Option<bool> {
        match r {
            vr::b => Some(self.b),
            vr::nb => Some(!self.b),
            _ => None,
        }
    }
    fn set_boolean(&mut self, r: u32, x: bool) -> bool {
        if r != vr::b {
            return false;
        }
        self.b = x;
        true
    }
    fn initialize(&mut self, _: f64, _: &mut dyn Log) -> Result<(), ModelError> {
        self.y = 0.0;
        Ok(())
    }
    fn do_step(&mut self, _: f64, h: f64, _: &mut dyn Log) -> Result<(), ModelError> {
        self.y += (self.u + self.w) * h;
        Ok(())
    }
}

fn callbacks() -> Fmi2CallbackFunctions {
    Fmi2CallbackFunctions { logger: None, allocate_memory: None, free_memory: None, step_finished: None, component_environment: null_mut() }
}

#[test]
fn fmi2_sets_gets_and_steps_allocate_nothing() {
    let name = CString::new("steps").unwrap();
    let guid = CString::new(MODEL_INFO.guid).unwrap();
    let cb = callbacks();
    let c = unsafe { x::instantiate::<Steps>(name.as_ptr(), FMI2_CO_SIMULATION, guid.as_ptr(), null(), &cb, 0, 0) };
    assert!(!c.is_null());
    unsafe {
        assert_eq!(x::setup_experiment::<Steps>(c, 0, 0.0, 0.0, 0, 0.0), Fmi2Status::OK);
        assert_eq!(x::enter_initialization_mode::<Steps>(c), Fmi2Status::OK);
        assert_eq!(x::exit_initialization_mode::<Steps>(c), Fmi2Status::OK);
    }
    let (reals, ints, bools) = ([vr::u, vr::w], [vr::n, vr::gear], [vr::b]);
    let mut t = 0.0;
    let (mut y, mut m, mut nb) = ([0.0; 2], [0; 2], [0; 1]);
    let mut statuses = Vec::with_capacity(128);
    let n = allocations(|| {
        for k in 0..10 {
            let u = if k == 3 { 5.0 } else { 0.5 }; // 5 is clamped to 1, with fmi2Warning
            unsafe {
                statuses.push(x::set_real::<Steps>(c, reals.as_ptr(), 2, [u, 0.25].as_ptr()));
                statuses.push(x::set_integer::<Steps>(c, ints.as_ptr(), 2, [k, 1 + k % 2].as_ptr()));
                statuses.push(x::set_boolean::<Steps>(c, bools.as_ptr(), 1, [k % 2].as_ptr()));
                statuses.push(x::get_real::<Steps>(c, [vr::y, vr::u].as_ptr(), 2, y.as_mut_ptr()));
                statuses.push(x::get_integer::<Steps>(c, [vr::m, vr::gear].as_ptr(), 2, m.as_mut_ptr()));
                statuses.push(x::get_boolean::<Steps>(c, [vr::nb].as_ptr(), 1, nb.as_mut_ptr()));
                statuses.push(x::do_step::<Steps>(c, t, 0.1, FMI2_TRUE));
            }
            t += 0.1;
        }
    });
    let warned = statuses.iter().filter(|&&s| s == Fmi2Status::Warning).count();
    assert!(statuses.iter().all(|&s| s == Fmi2Status::OK || s == Fmi2Status::Warning) && warned == 1, "{statuses:?}");
    assert_eq!((m, nb, y[1]), ([9 + 2, 2], [FMI2_FALSE], 0.5), "the last values set are read back");
    assert_eq!(n, 0, "allocations on the good path of 70 calls");
    // a refusal says why, in a message: the counter sees its allocation
    let refused = allocations(|| assert_eq!(unsafe { x::set_integer::<Steps>(c, &vr::gear, 1, &3) }, Fmi2Status::Error));
    assert!(refused > 0);
    unsafe { x::free_instance::<Steps>(c) };
}

#[test]
fn fmi3_sets_gets_and_steps_allocate_nothing() {
    let name = CString::new("steps3").unwrap();
    let token = CString::new(MODEL_INFO.guid).unwrap();
    let c = unsafe {
        x3::instantiate_co_simulation::<Steps>(name.as_ptr(), token.as_ptr(), null(), 0, 0, 0, 0, null(), 0, null_mut(), None, None)
    };
    assert!(!c.is_null());
    unsafe {
        assert_eq!(x3::enter_initialization_mode::<Steps>(c, 0, 0.0, 0.0, 0, 0.0), Fmi2Status::OK);
        assert_eq!(x::exit_initialization_mode::<Steps>(c), Fmi2Status::OK);
    }
    let time = describe::time_vr(&MODEL_INFO).unwrap();
    let mut t = 0.0;
    let (mut y, mut m, mut g, mut nb) = ([0.0; 3], [0; 1], [0i64; 1], [0u8; 1]);
    let (mut event, mut terminate, mut early, mut last) = (0u8, 0u8, 0u8, 0.0);
    let mut statuses = Vec::with_capacity(128);
    let n = allocations(|| {
        for k in 0..10 {
            unsafe {
                statuses.push(x3::set_float64::<Steps>(c, [vr::u, vr::w].as_ptr(), 2, [0.5, 0.25].as_ptr(), 2));
                statuses.push(x3::set_int32::<Steps>(c, &vr::n, 1, &k, 1));
                statuses.push(x3::set_int64::<Steps>(c, &vr::gear, 1, &(1 + i64::from(k % 2)), 1));
                statuses.push(x3::set_boolean::<Steps>(c, &vr::b, 1, &u8::from(k % 2 == 1), 1));
                statuses.push(x3::get_float64::<Steps>(c, [vr::y, time, vr::u].as_ptr(), 3, y.as_mut_ptr(), 3));
                statuses.push(x3::get_int32::<Steps>(c, &vr::m, 1, m.as_mut_ptr(), 1));
                statuses.push(x3::get_int64::<Steps>(c, &vr::gear, 1, g.as_mut_ptr(), 1));
                statuses.push(x3::get_boolean::<Steps>(c, &vr::nb, 1, nb.as_mut_ptr(), 1));
                statuses.push(x3::do_step::<Steps>(c, t, 0.1, 1, &mut event, &mut terminate, &mut early, &mut last));
            }
            t += 0.1;
        }
    });
    assert!(statuses.iter().all(|&s| s == Fmi2Status::OK), "{statuses:?}");
    assert_eq!((m, g, nb, y[1], y[2]), ([9 + 2], [2], [0], t - 0.1, 0.5), "the last values set are read back");
    assert_eq!(n, 0, "allocations on the good path of 90 calls");
    unsafe { x::free_instance::<Steps>(c) };
}
