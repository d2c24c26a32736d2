//! Keeps driver noise off stderr.
//!
//! Mesa's Vulkan drivers (lavapipe included) enable the Wayland surface extension, and on a
//! machine with no Wayland compositor libwayland-client then logs `error: XDG_RUNTIME_DIR is
//! invalid or not set in the environment.` straight to stderr. defish never presents to a
//! window, so before the first instance is made it gives libwayland-client a log handler that
//! drops its messages. Only that library's log is affected; nothing of defish's own is hidden.
//! Set `DEFISH_DEBUG=1` to leave the library's log alone.

/// Installs the silent handler once; does nothing where libwayland-client is absent.
pub fn silence_wayland_log() {
    #[cfg(all(unix, not(target_os = "macos")))]
    {
        static ONCE: std::sync::Once = std::sync::Once::new();
        ONCE.call_once(|| {
            if std::env::var_os("DEFISH_DEBUG").is_none() {
                install();
            }
        });
    }
}

#[cfg(all(unix, not(target_os = "macos")))]
fn install() {
    use std::ffi::{c_char, c_void};

    // `wl_log_func_t` is `void (*)(const char *fmt, va_list args)`; the handler reads neither
    // argument, so the `va_list` is taken as an opaque pointer-sized value.
    type Handler = unsafe extern "C" fn(*const c_char, *mut c_void);
    unsafe extern "C" fn drop_message(_fmt: *const c_char, _args: *mut c_void) {}

    // SAFETY: loading libwayland-client runs no initialisers with preconditions, and
    // `wl_log_set_handler_client` has exactly the declared signature (wayland-client-core.h).
    // The library is leaked so that the handler stays installed for the whole process and is
    // the same copy Mesa links against.
    unsafe {
        let Ok(lib) = libloading::Library::new("libwayland-client.so.0") else { return };
        if let Ok(set) =
            lib.get::<unsafe extern "C" fn(Handler)>(b"wl_log_set_handler_client\0")
        {
            set(drop_message);
        }
        std::mem::forget(lib);
    }
}
