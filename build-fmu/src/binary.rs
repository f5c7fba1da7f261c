//! The model description, read from the FMU's own binary: every FMU of this glue exports
//! `fmi_glue_model_description` (`fmi_glue::export::model_description`), which writes the
//! description its declaration generates. The library is loaded here, on the machine that
//! built it, to ask.

use crate::Error;
use std::ffi::{CStr, CString, c_char, c_void};
use std::path::Path;

type Describe = unsafe extern "C" fn(u32, *mut u8, usize) -> usize;

/// A shared library loaded with `dlopen`, closed when dropped.
pub struct Library(*mut c_void);

impl Drop for Library {
    fn drop(&mut self) {
        // SAFETY: the handle came from dlopen and nothing of the library outlives it.
        unsafe { libc::dlclose(self.0) };
    }
}

fn dl_error() -> String {
    // SAFETY: dlerror returns NULL or a message valid until the next dl call.
    let p: *const c_char = unsafe { libc::dlerror() };
    if p.is_null() {
        return "unknown error".into();
    }
    // SAFETY: non-NULL, NUL-terminated.
    unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
}

impl Library {
    /// Loads `lib` (running its initializers: a Rust cdylib of this glue has none of its own).
    pub fn open(lib: &Path) -> Result<Library, Error> {
        let c_path = CString::new(lib.as_os_str().as_encoded_bytes())
            .map_err(|_| Error::Message(format!("{}: a path with a NUL byte", lib.display())))?;
        // SAFETY: see above; the path is NUL-terminated.
        let handle = unsafe { libc::dlopen(c_path.as_ptr(), libc::RTLD_NOW | libc::RTLD_LOCAL) };
        if handle.is_null() {
            return Err(Error::Message(format!("cannot load {}: {}", lib.display(), dl_error())));
        }
        Ok(Library(handle))
    }

    /// The address of `name`, or `None` if the library does not export it.
    pub fn symbol(&self, name: &str) -> Option<*mut c_void> {
        let symbol = CString::new(name).ok()?;
        // SAFETY: the handle is live; the name is NUL-terminated.
        let f = unsafe { libc::dlsym(self.0, symbol.as_ptr()) };
        (!f.is_null()).then_some(f)
    }
}

/// The model description for each FMI version in `versions` (`None` for a version the binary
/// does not provide).
pub fn descriptions(lib: &Path, versions: &[u32]) -> Result<Vec<Option<String>>, Error> {
    let library = Library::open(lib)?;
    let Some(f) = library.symbol(fmi_glue_symbol()) else {
        return Err(Error::Message(format!(
            "{} exports no {}: is it an FMU of the fmi-glue glue (fmi_glue::model! and export_fmu!)?",
            lib.display(),
            fmi_glue_symbol()
        )));
    };
    // SAFETY: the glue defines the symbol with exactly this signature.
    let describe: Describe = unsafe { std::mem::transmute::<*mut c_void, Describe>(f) };
    versions
        .iter()
        .map(|&v| {
            // SAFETY: NULL with capacity 0 asks for the length only.
            let n = unsafe { describe(v, std::ptr::null_mut(), 0) };
            if n == 0 {
                return Ok(None);
            }
            let mut buf = vec![0u8; n];
            // SAFETY: buf has n writable bytes.
            let m = unsafe { describe(v, buf.as_mut_ptr(), n) };
            if m != n {
                return Err(Error::Message(format!("{}: the FMI {v} description changed length between two calls", lib.display())));
            }
            String::from_utf8(buf)
                .map(Some)
                .map_err(|_| Error::Message(format!("{}: the FMI {v} description is not UTF-8", lib.display())))
        })
        .collect()
}

fn fmi_glue_symbol() -> &'static str {
    fmi_glue::export::DESCRIPTION_SYMBOL
}
