//! Messages to the importer's `fmi2CallbackLogger`, by category.

use crate::category;
use crate::ffi::{Fmi2CallbackLogger, Fmi2ComponentEnvironment, Fmi2Status};
use crate::ffi3::Fmi3LogMessageCallback;
use std::ffi::{CStr, CString};

/// The version of the standard an instance was created through (`fmi2Instantiate` or
/// `fmi3InstantiateCoSimulation`): it names the functions and types in messages and chooses
/// the logger's callback.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fmi {
    /// FMI 2.0.
    V2,
    /// FMI 3.0.
    V3,
}

/// The importer's logging function, as the version's header declares it.
#[derive(Debug, Clone, Copy)]
enum Callback {
    Fmi2(Fmi2CallbackLogger),
    Fmi3(Fmi3LogMessageCallback),
}

/// The categories the glue itself writes to (every model description declares them, see
/// [`category::REQUIRED`]). Each is one bit of [`Logger`]'s mask, so that the check before a
/// message (made on every FMI call for `logCalls`) is a bit test, not a string compare.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Known {
    /// `logEvents`: what the model reports (see [`crate::Log::event`]).
    Events = 0,
    /// `logStatusWarning`: messages with status Warning.
    Warning = 1,
    /// `logStatusDiscard`: messages with status Discard.
    Discard = 2,
    /// `logStatusError`: messages with status Error (why a call was refused).
    Error = 3,
    /// `logStatusFatal`: messages with status Fatal.
    Fatal = 4,
    /// `logCalls`: the name of every FMI function called.
    Calls = 5,
}

impl Known {
    /// Every category, in the order of [`category::REQUIRED`].
    pub const ALL: [Known; 6] = [Known::Events, Known::Warning, Known::Discard, Known::Error, Known::Fatal, Known::Calls];

    /// The category's name in the model description.
    pub fn name(self) -> &'static str {
        category::REQUIRED[self as usize]
    }

    fn c_name(self) -> &'static CStr {
        match self {
            Known::Events => c"logEvents",
            Known::Warning => c"logStatusWarning",
            Known::Discard => c"logStatusDiscard",
            Known::Error => c"logStatusError",
            Known::Fatal => c"logStatusFatal",
            Known::Calls => c"logCalls",
        }
    }

    const fn bit(self) -> u8 {
        1 << (self as u8)
    }
}

/// The logger of one instance: the importer's callback, the instance name and which of the
/// model description's categories are enabled.
///
/// Policy: `logStatusError` and `logStatusFatal` are enabled from the start, whatever
/// `loggingOn` says, so that an error is never returned without its reason (as in
/// Reference-FMUs); the other categories follow `loggingOn` and `fmi2SetDebugLogging`.
#[derive(Debug)]
pub struct Logger {
    callback: Callback,
    environment: Fmi2ComponentEnvironment,
    instance_name: CString,
    categories: &'static [&'static str],
    enabled: Vec<bool>,
    /// The glue's own categories that are declared and enabled, one bit per [`Known`]:
    /// derived from `enabled` whenever it changes.
    known_on: u8,
}

fn c_string(text: &str) -> CString {
    // An interior NUL would end the message early: show it instead.
    CString::new(text.replace('\0', "\\0")).unwrap_or_default()
}

impl Logger {
    /// The logger of an FMI 2.0 instance: `callback` (may be NULL) with the importer's
    /// `environment`; `categories` are those the model description declares, all enabled when
    /// `logging_on`.
    pub fn new(
        callback: Fmi2CallbackLogger,
        environment: Fmi2ComponentEnvironment,
        instance_name: &str,
        categories: &'static [&'static str],
        logging_on: bool,
    ) -> Self {
        Self::with(Callback::Fmi2(callback), environment, instance_name, categories, logging_on)
    }

    /// The logger of an FMI 3.0 instance: `fmi3LogMessageCallback` has no instance name, so
    /// every message starts with it (`[name] ...`).
    pub fn fmi3(
        callback: Fmi3LogMessageCallback,
        environment: Fmi2ComponentEnvironment,
        instance_name: &str,
        categories: &'static [&'static str],
        logging_on: bool,
    ) -> Self {
        Self::with(Callback::Fmi3(callback), environment, instance_name, categories, logging_on)
    }

    fn with(
        callback: Callback,
        environment: Fmi2ComponentEnvironment,
        instance_name: &str,
        categories: &'static [&'static str],
        logging_on: bool,
    ) -> Self {
        let enabled = categories
            .iter()
            .map(|c| logging_on || *c == category::ERROR || *c == category::FATAL)
            .collect();
        let mut logger =
            Logger { callback, environment, instance_name: c_string(instance_name), categories, enabled, known_on: 0 };
        logger.update_known();
        logger
    }

    /// The version of the standard this logger's instance was created through.
    #[inline]
    pub fn fmi(&self) -> Fmi {
        match self.callback {
            Callback::Fmi2(_) => Fmi::V2,
            Callback::Fmi3(_) => Fmi::V3,
        }
    }

    fn has_callback(&self) -> bool {
        match self.callback {
            Callback::Fmi2(f) => f.is_some(),
            Callback::Fmi3(f) => f.is_some(),
        }
    }

    fn update_known(&mut self) {
        self.known_on = Known::ALL
            .iter()
            .filter(|k| self.is_enabled(k.name()))
            .fold(0, |m, k| m | k.bit());
    }

    /// Is the category named `category` declared and enabled? (By name: for the glue's own
    /// categories [`Logger::enabled`] is the bit test.)
    pub fn is_enabled(&self, category: &str) -> bool {
        self.categories.iter().zip(&self.enabled).any(|(c, on)| *c == category && *on)
    }

    /// Is one of the glue's own categories declared and enabled: one bit test.
    #[inline]
    pub fn enabled(&self, category: Known) -> bool {
        self.known_on & category.bit() != 0
    }

    /// `fmi2SetDebugLogging`: with no categories, all are switched; else the named ones.
    /// Returns the names that are not declared (nothing is changed then).
    pub fn set_debug_logging(&mut self, on: bool, names: &[String]) -> Result<(), Vec<String>> {
        if names.is_empty() {
            self.enabled.iter_mut().for_each(|e| *e = on);
            self.update_known();
            return Ok(());
        }
        let unknown: Vec<String> =
            names.iter().filter(|n| !self.categories.contains(&n.as_str())).cloned().collect();
        if !unknown.is_empty() {
            return Err(unknown);
        }
        for (c, e) in self.categories.iter().zip(self.enabled.iter_mut()) {
            if names.iter().any(|n| n == c) {
                *e = on;
            }
        }
        self.update_known();
        Ok(())
    }

    /// Sends `message` if the category named `category` is enabled.
    pub fn log(&self, status: Fmi2Status, category: &str, message: &str) {
        if !self.has_callback() || !self.is_enabled(category) {
            return;
        }
        self.send(status, &c_string(category), message);
    }

    /// Sends `message` if the glue's category `category` is enabled (a bit test first).
    #[inline]
    pub fn log_known(&self, status: Fmi2Status, category: Known, message: &str) {
        if self.enabled(category) {
            self.send(status, category.c_name(), message);
        }
    }

    #[cold]
    fn send(&self, status: Fmi2Status, category: &CStr, message: &str) {
        match self.callback {
            Callback::Fmi2(Some(callback)) => {
                let message = c_string(message);
                // SAFETY: the callback was given by the importer for this purpose; every string
                // passed is NUL-terminated and lives until the call returns; "%s" consumes
                // exactly one `const char*` argument.
                unsafe {
                    callback(
                        self.environment,
                        self.instance_name.as_ptr(),
                        status,
                        category.as_ptr(),
                        c"%s".as_ptr(),
                        message.as_ptr(),
                    );
                }
            }
            Callback::Fmi3(Some(callback)) => {
                let message = c_string(&format!("[{}] {message}", self.instance_name.to_string_lossy()));
                // SAFETY: as above; the FMI 3.0 callback takes the message as it is (no format).
                unsafe { callback(self.environment, status, category.as_ptr(), message.as_ptr()) };
            }
            Callback::Fmi2(None) | Callback::Fmi3(None) => {}
        }
    }

    /// A message with status Error in the category `logStatusError`.
    pub fn error(&self, message: &str) {
        self.log_known(Fmi2Status::Error, Known::Error, message);
    }
}

/// A logger for a model's own messages during one call.
pub(crate) struct ModelLog<'a>(pub &'a Logger);

impl crate::Log for ModelLog<'_> {
    fn event(&mut self, message: &str) {
        self.0.log_known(Fmi2Status::OK, Known::Events, message);
    }
    fn warning(&mut self, message: &str) {
        self.0.log_known(Fmi2Status::Warning, Known::Warning, message);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bit_mask_follows_the_named_categories() {
        let mut l = Logger::new(None, std::ptr::null_mut(), "x", &category::REQUIRED, false);
        for k in Known::ALL {
            assert_eq!(l.enabled(k), l.is_enabled(k.name()), "{k:?}");
        }
        assert!(l.enabled(Known::Error) && l.enabled(Known::Fatal) && !l.enabled(Known::Calls));
        l.set_debug_logging(true, &["logCalls".to_owned()]).unwrap();
        assert!(l.enabled(Known::Calls) && !l.enabled(Known::Events));
        l.set_debug_logging(false, &[]).unwrap();
        assert!(Known::ALL.iter().all(|k| !l.enabled(*k)));
        l.set_debug_logging(true, &[]).unwrap();
        assert!(Known::ALL.iter().all(|k| l.enabled(*k)));
        // A category the model description does not declare is never on.
        let partial: &'static [&'static str] = &["logEvents", "logStatusError"];
        let l = Logger::new(None, std::ptr::null_mut(), "x", partial, true);
        assert!(l.enabled(Known::Events) && l.enabled(Known::Error) && !l.enabled(Known::Calls) && !l.enabled(Known::Fatal));
        for k in Known::ALL {
            assert_eq!(k.c_name().to_str().unwrap(), k.name());
        }
    }
}
