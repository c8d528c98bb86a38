//! The validation layer's messages: each instance's messenger writes what the
//! layer reports into a sink of its own, which its `Gpu` reads and tests check.

use ash::vk;
use std::ffi::{c_void, CStr};
use std::sync::{Arc, Mutex};

pub(crate) const VALIDATION_LAYER: &CStr = c"VK_LAYER_KHRONOS_validation";

/// The messages one instance's validation layer reported (warnings and errors):
/// each `Gpu` has its own, so tests running in parallel cannot blame each other.
pub(crate) type Sink = Arc<Mutex<Vec<String>>>;

/// Called by the validation layer with the instance's sink as user data.
///
/// SAFETY (of the body): the layer passes a valid callback-data pointer whose
/// `p_message` is a NUL-terminated string for the duration of the call, and
/// `user` is the `Mutex` of the sink that `Shared` keeps alive until after the
/// messenger is destroyed.
pub(crate) unsafe extern "system" fn debug_callback(
    severity: vk::DebugUtilsMessageSeverityFlagsEXT,
    _ty: vk::DebugUtilsMessageTypeFlagsEXT,
    data: *const vk::DebugUtilsMessengerCallbackDataEXT<'_>,
    user: *mut c_void,
) -> vk::Bool32 {
    // SAFETY: see the function comment; a null pointer is checked.
    let msg = unsafe {
        if data.is_null() || (*data).p_message.is_null() {
            "(no message)".to_string()
        } else {
            CStr::from_ptr((*data).p_message)
                .to_string_lossy()
                .into_owned()
        }
    };
    if user.is_null() {
        return vk::FALSE;
    }
    // SAFETY: see the function comment.
    let sink = unsafe { &*(user as *const Mutex<Vec<String>>) };
    if let Ok(mut v) = sink.lock() {
        v.push(format!("{severity:?}: {msg}"));
    }
    vk::FALSE
}
