// The shader's code tables; see the module's documentation on `pub mod codes` in
// src/gpu/mod.rs. Included by build.rs too, so: nothing but the tables and `code`.

/// The sampling kernels (`Interp`).
pub const INTERP: [&str; 4] = ["INTERP_NEAREST", "INTERP_BILINEAR", "INTERP_BICUBIC", "INTERP_LANCZOS3"];

/// The lens models (`Lens`): the ideal ones, then the calibrated ones.
pub const LENS: [&str; 10] = [
    "LENS_EQUIDISTANT",
    "LENS_EQUISOLID",
    "LENS_STEREOGRAPHIC",
    "LENS_ORTHOGRAPHIC",
    "LENS_KANNALA_BRANDT",
    "LENS_DOUBLE_SPHERE",
    "LENS_OCAM",
    "LENS_EUCM",
    "LENS_LENSFUN",
    "LENS_DIGITAL",
];

/// The output projections (`Projection`).
pub const PROJECTION: [&str; 7] = [
    "PROJECTION_LATLONG",
    "PROJECTION_PERSPECTIVE",
    "PROJECTION_CYLINDRICAL",
    "PROJECTION_STEREOGRAPHIC",
    "PROJECTION_FISHEYE",
    "PROJECTION_CUBEMAP",
    "PROJECTION_EAC",
];

/// The code of `name` in `table` (its index); a name the table lacks fails to compile where
/// it is used in a constant, and panics otherwise.
pub const fn code(table: &[&str], name: &str) -> u32 {
    let mut i = 0;
    while i < table.len() {
        let (a, b) = (table[i].as_bytes(), name.as_bytes());
        if a.len() == b.len() {
            let mut j = 0;
            while j < a.len() && a[j] == b[j] {
                j += 1;
            }
            if j == a.len() {
                return i as u32;
            }
        }
        i += 1;
    }
    panic!("a shader code name missing from its table in src/gpu/codes.rs")
}
