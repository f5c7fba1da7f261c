//! The FMI 3.0 Co-Simulation functions the importer calls (FMI 3.0.1, `fmi3FunctionTypes.h`),
//! resolved from an FMU's shared library. `fmi3Boolean` is C's `bool`, Rust's `bool`;
//! `fmi3Instance` an opaque pointer; a status the same integers as FMI 2.0's.

use std::ffi::{c_char, c_int, c_void};

pub(crate) type Inst = *mut c_void;
type Get<T> = unsafe extern "C" fn(Inst, *const u32, usize, *mut T, usize) -> c_int;
type Set<T> = unsafe extern "C" fn(Inst, *const u32, usize, *const T, usize) -> c_int;
/// `fmi3LogMessageCallback` (not variadic in FMI 3.0: the message comes formatted).
pub(crate) type LogMessage = extern "C" fn(*mut c_void, c_int, *const c_char, *const c_char);

#[allow(clippy::type_complexity)]
pub(crate) struct Api {
    pub instantiate: unsafe extern "C" fn(*const c_char, *const c_char, *const c_char, bool, bool, bool, bool, *const u32, usize, *mut c_void, Option<LogMessage>, *const c_void) -> Inst,
    pub free_instance: unsafe extern "C" fn(Inst),
    pub enter_initialization_mode: unsafe extern "C" fn(Inst, bool, f64, f64, bool, f64) -> c_int,
    pub exit_initialization_mode: unsafe extern "C" fn(Inst) -> c_int,
    pub terminate: unsafe extern "C" fn(Inst) -> c_int,
    pub reset: unsafe extern "C" fn(Inst) -> c_int,
    pub get_float32: Get<f32>,
    pub set_float32: Set<f32>,
    pub get_float64: Get<f64>,
    pub set_float64: Set<f64>,
    pub get_int8: Get<i8>,
    pub set_int8: Set<i8>,
    pub get_uint8: Get<u8>,
    pub set_uint8: Set<u8>,
    pub get_int16: Get<i16>,
    pub set_int16: Set<i16>,
    pub get_uint16: Get<u16>,
    pub set_uint16: Set<u16>,
    pub get_int32: Get<i32>,
    pub set_int32: Set<i32>,
    pub get_uint32: Get<u32>,
    pub set_uint32: Set<u32>,
    pub get_int64: Get<i64>,
    pub set_int64: Set<i64>,
    pub get_uint64: Get<u64>,
    pub set_uint64: Set<u64>,
    pub get_boolean: Get<bool>,
    pub set_boolean: Set<bool>,
    pub get_string: Get<*const c_char>,
    pub set_string: Set<*const c_char>,
    pub get_binary: unsafe extern "C" fn(Inst, *const u32, usize, *mut usize, *mut *const u8, usize) -> c_int,
    pub set_binary: unsafe extern "C" fn(Inst, *const u32, usize, *const usize, *const *const u8, usize) -> c_int,
    pub do_step: unsafe extern "C" fn(Inst, f64, f64, bool, *mut bool, *mut bool, *mut bool, *mut f64) -> c_int,
}

/// The functions this importer calls, each of which an FMI 3.0 Co-Simulation FMU exports.
pub const REQUIRED_SYMBOLS: [&str; 34] = [
    "fmi3GetVersion", "fmi3InstantiateCoSimulation", "fmi3FreeInstance", "fmi3EnterInitializationMode",
    "fmi3ExitInitializationMode", "fmi3Terminate", "fmi3Reset", "fmi3GetFloat32", "fmi3SetFloat32",
    "fmi3GetFloat64", "fmi3SetFloat64", "fmi3GetInt8", "fmi3SetInt8", "fmi3GetUInt8", "fmi3SetUInt8",
    "fmi3GetInt16", "fmi3SetInt16", "fmi3GetUInt16", "fmi3SetUInt16", "fmi3GetInt32", "fmi3SetInt32",
    "fmi3GetUInt32", "fmi3SetUInt32", "fmi3GetInt64", "fmi3SetInt64", "fmi3GetUInt64", "fmi3SetUInt64",
    "fmi3GetBoolean", "fmi3SetBoolean", "fmi3GetString", "fmi3SetString", "fmi3GetBinary", "fmi3SetBinary", "fmi3DoStep",
];

impl Api {
    /// # Safety
    /// `handle` is a live library handle exporting every one of [`REQUIRED_SYMBOLS`] and
    /// `fmi3DoStep`, each with the standard's signature.
    pub(crate) unsafe fn resolve(handle: *mut c_void) -> Api {
        macro_rules! sym {
            ($name:literal) => {{
                // SAFETY: the caller's promise: the symbol exists with the standard's signature
                // (the target type is the field it is assigned to).
                #[allow(clippy::missing_transmute_annotations)]
                unsafe { std::mem::transmute::<*mut c_void, _>(libc::dlsym(handle, concat!($name, "\0").as_ptr().cast())) }
            }};
        }
        Api {
            instantiate: sym!("fmi3InstantiateCoSimulation"),
            free_instance: sym!("fmi3FreeInstance"),
            enter_initialization_mode: sym!("fmi3EnterInitializationMode"),
            exit_initialization_mode: sym!("fmi3ExitInitializationMode"),
            terminate: sym!("fmi3Terminate"),
            reset: sym!("fmi3Reset"),
            get_float32: sym!("fmi3GetFloat32"),
            set_float32: sym!("fmi3SetFloat32"),
            get_float64: sym!("fmi3GetFloat64"),
            set_float64: sym!("fmi3SetFloat64"),
            get_int8: sym!("fmi3GetInt8"),
            set_int8: sym!("fmi3SetInt8"),
            get_uint8: sym!("fmi3GetUInt8"),
            set_uint8: sym!("fmi3SetUInt8"),
            get_int16: sym!("fmi3GetInt16"),
            set_int16: sym!("fmi3SetInt16"),
            get_uint16: sym!("fmi3GetUInt16"),
            set_uint16: sym!("fmi3SetUInt16"),
            get_int32: sym!("fmi3GetInt32"),
            set_int32: sym!("fmi3SetInt32"),
            get_uint32: sym!("fmi3GetUInt32"),
            set_uint32: sym!("fmi3SetUInt32"),
            get_int64: sym!("fmi3GetInt64"),
            set_int64: sym!("fmi3SetInt64"),
            get_uint64: sym!("fmi3GetUInt64"),
            set_uint64: sym!("fmi3SetUInt64"),
            get_boolean: sym!("fmi3GetBoolean"),
            set_boolean: sym!("fmi3SetBoolean"),
            get_string: sym!("fmi3GetString"),
            set_string: sym!("fmi3SetString"),
            get_binary: sym!("fmi3GetBinary"),
            set_binary: sym!("fmi3SetBinary"),
            do_step: sym!("fmi3DoStep"),
        }
    }
}

/// Bytes as lower-case hexadecimal, as an FMI 3.0 description writes a Binary start value.
pub fn hex(bytes: &[u8]) -> String {
    use std::fmt::Write as _;
    let mut s = String::with_capacity(2 * bytes.len());
    for b in bytes {
        let _ = write!(s, "{b:02x}");
    }
    s
}

/// The bytes of hexadecimal text (either case), or why it is none.
pub fn unhex(text: &str) -> Result<Vec<u8>, String> {
    if !text.len().is_multiple_of(2) {
        return Err(format!("'{text}' has an odd number of hexadecimal digits"));
    }
    (0..text.len())
        .step_by(2)
        .map(|i| text.get(i..i + 2).and_then(|d| u8::from_str_radix(d, 16).ok()).ok_or_else(|| format!("'{text}' is not hexadecimal bytes")))
        .collect()
}
