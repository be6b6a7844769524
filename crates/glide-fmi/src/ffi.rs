//! The FMI C API, loaded from an FMU's shared library: FMI 2.0 and 3.0 function tables, one instance type
//! over both, status checks that name the function, and the logger callbacks.
//!
//! Every `unsafe` block here calls a function of the FMU's library with arguments built to the standard's
//! signatures (value-reference arrays and value buffers of the lengths passed, live instance pointers).

use std::ffi::{CStr, CString, c_char, c_int, c_void};
use std::path::Path;
use std::sync::Mutex;

use libloading::Library;

use crate::error::FmiError;
use crate::md::{ModelDescription, VarType, Version};

/// Which FMI interface an instance uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// Model exchange: Glide integrates the states.
    ModelExchange,
    /// Co-simulation: the FMU steps itself.
    CoSimulation,
}

type Comp = *mut c_void;

// ---- FMI 2 ----
type F2Logger =
    unsafe extern "C" fn(*mut c_void, *const c_char, c_int, *const c_char, *const c_char, ...);
#[repr(C)]
struct F2Callbacks {
    logger: F2Logger,
    allocate: unsafe extern "C" fn(usize, usize) -> *mut c_void,
    free: unsafe extern "C" fn(*mut c_void),
    step_finished: Option<unsafe extern "C" fn(*mut c_void, c_int)>,
    env: *mut c_void,
}
#[repr(C)]
#[derive(Default)]
struct F2EventInfo {
    new_discrete_states_needed: c_int,
    terminate_simulation: c_int,
    nominals_changed: c_int,
    values_changed: c_int,
    next_event_time_defined: c_int,
    next_event_time: f64,
}

unsafe extern "C" {
    fn glide_fmi2_logger(
        env: *mut c_void,
        instance: *const c_char,
        status: c_int,
        category: *const c_char,
        message: *const c_char,
        ...
    );
    fn glide_fmi2_calloc(n: usize, size: usize) -> *mut c_void;
    fn glide_fmi2_free(p: *mut c_void);
}

/// Where an instance's log messages go (the instance environment pointer points here).
#[derive(Debug, Default)]
pub struct Log {
    lines: Mutex<Vec<String>>,
}

impl Log {
    fn push(&self, status: c_int, category: &str, message: &str) {
        if let Ok(mut l) = self.lines.lock() {
            if l.len() >= 64 {
                l.remove(0);
            }
            l.push(format!("[{}] {category}: {message}", status_name(status)));
        }
    }

    /// The messages so far.
    pub fn lines(&self) -> Vec<String> {
        self.lines.lock().map(|l| l.clone()).unwrap_or_default()
    }
}

fn cstr(p: *const c_char) -> String {
    if p.is_null() {
        String::new()
    } else {
        // SAFETY: the FMU passes NUL-terminated strings, valid for the call.
        unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
    }
}

/// Called by the C shim with the formatted FMI 2 message.
///
/// # Safety
/// `env` is the `Log` an instance was created with; the strings are NUL-terminated.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn glide_fmi2_log_message(
    env: *mut c_void,
    _instance: *const c_char,
    status: c_int,
    category: *const c_char,
    message: *const c_char,
) {
    if env.is_null() {
        return;
    }
    // SAFETY: env is the boxed Log of a live instance.
    let log = unsafe { &*(env as *const Log) };
    log.push(status, &cstr(category), &cstr(message));
}

unsafe extern "C" fn fmi3_log(
    env: *mut c_void,
    status: c_int,
    category: *const c_char,
    message: *const c_char,
) {
    if env.is_null() {
        return;
    }
    // SAFETY: env is the boxed Log of a live instance.
    let log = unsafe { &*(env as *const Log) };
    log.push(status, &cstr(category), &cstr(message));
}

/// Name of an FMI status code.
pub fn status_name(s: c_int) -> &'static str {
    match s {
        0 => "OK",
        1 => "Warning",
        2 => "Discard",
        3 => "Error",
        4 => "Fatal",
        5 => "Pending",
        _ => "unknown status",
    }
}

macro_rules! table {
    ($name:ident { $($field:ident : $sym:literal => $ty:ty),* $(,)? }) => {
        #[derive(Clone, Copy)]
        struct $name { $($field: $ty),* }
        impl $name {
            fn load(lib: &Library, fmu: &str) -> Result<$name, FmiError> {
                Ok($name { $($field: sym(lib, fmu, $sym)?),* })
            }
        }
    };
}

fn sym<T: Copy>(lib: &Library, fmu: &str, name: &'static str) -> Result<T, FmiError> {
    // SAFETY: the symbol's type is the standard's signature for `name`.
    unsafe { lib.get::<T>(name.as_bytes()) }
        .map(|s| *s)
        .map_err(|e| {
            FmiError::new(
                fmu,
                name,
                format!("the library has no symbol `{name}`: {e}"),
            )
        })
}

table!(Fmi2 {
    instantiate: "fmi2Instantiate" => unsafe extern "C" fn(*const c_char, c_int, *const c_char, *const c_char, *const F2Callbacks, c_int, c_int) -> Comp,
    free_instance: "fmi2FreeInstance" => unsafe extern "C" fn(Comp),
    setup_experiment: "fmi2SetupExperiment" => unsafe extern "C" fn(Comp, c_int, f64, f64, c_int, f64) -> c_int,
    enter_init: "fmi2EnterInitializationMode" => unsafe extern "C" fn(Comp) -> c_int,
    exit_init: "fmi2ExitInitializationMode" => unsafe extern "C" fn(Comp) -> c_int,
    terminate: "fmi2Terminate" => unsafe extern "C" fn(Comp) -> c_int,
    get_real: "fmi2GetReal" => unsafe extern "C" fn(Comp, *const u32, usize, *mut f64) -> c_int,
    set_real: "fmi2SetReal" => unsafe extern "C" fn(Comp, *const u32, usize, *const f64) -> c_int,
    get_integer: "fmi2GetInteger" => unsafe extern "C" fn(Comp, *const u32, usize, *mut c_int) -> c_int,
    set_integer: "fmi2SetInteger" => unsafe extern "C" fn(Comp, *const u32, usize, *const c_int) -> c_int,
    get_boolean: "fmi2GetBoolean" => unsafe extern "C" fn(Comp, *const u32, usize, *mut c_int) -> c_int,
    set_boolean: "fmi2SetBoolean" => unsafe extern "C" fn(Comp, *const u32, usize, *const c_int) -> c_int,
});
table!(Fmi2Cs {
    do_step: "fmi2DoStep" => unsafe extern "C" fn(Comp, f64, f64, c_int) -> c_int,
});
/// `fmi2GetBooleanStatus`.
type Fmi2BoolStatus = unsafe extern "C" fn(Comp, c_int, *mut c_int) -> c_int;

/// `fmi2StatusKind` `fmi2Terminated`.
const FMI2_TERMINATED: c_int = 3;

table!(Fmi2Me {
    enter_event_mode: "fmi2EnterEventMode" => unsafe extern "C" fn(Comp) -> c_int,
    new_discrete_states: "fmi2NewDiscreteStates" => unsafe extern "C" fn(Comp, *mut F2EventInfo) -> c_int,
    enter_continuous: "fmi2EnterContinuousTimeMode" => unsafe extern "C" fn(Comp) -> c_int,
    completed_step: "fmi2CompletedIntegratorStep" => unsafe extern "C" fn(Comp, c_int, *mut c_int, *mut c_int) -> c_int,
    set_time: "fmi2SetTime" => unsafe extern "C" fn(Comp, f64) -> c_int,
    set_states: "fmi2SetContinuousStates" => unsafe extern "C" fn(Comp, *const f64, usize) -> c_int,
    get_derivatives: "fmi2GetDerivatives" => unsafe extern "C" fn(Comp, *mut f64, usize) -> c_int,
    get_indicators: "fmi2GetEventIndicators" => unsafe extern "C" fn(Comp, *mut f64, usize) -> c_int,
    get_states: "fmi2GetContinuousStates" => unsafe extern "C" fn(Comp, *mut f64, usize) -> c_int,
});

type F3Log = unsafe extern "C" fn(*mut c_void, c_int, *const c_char, *const c_char);
table!(Fmi3 {
    free_instance: "fmi3FreeInstance" => unsafe extern "C" fn(Comp),
    enter_init: "fmi3EnterInitializationMode" => unsafe extern "C" fn(Comp, bool, f64, f64, bool, f64) -> c_int,
    exit_init: "fmi3ExitInitializationMode" => unsafe extern "C" fn(Comp) -> c_int,
    terminate: "fmi3Terminate" => unsafe extern "C" fn(Comp) -> c_int,
    get_f64: "fmi3GetFloat64" => unsafe extern "C" fn(Comp, *const u32, usize, *mut f64, usize) -> c_int,
    set_f64: "fmi3SetFloat64" => unsafe extern "C" fn(Comp, *const u32, usize, *const f64, usize) -> c_int,
    get_f32: "fmi3GetFloat32" => unsafe extern "C" fn(Comp, *const u32, usize, *mut f32, usize) -> c_int,
    set_f32: "fmi3SetFloat32" => unsafe extern "C" fn(Comp, *const u32, usize, *const f32, usize) -> c_int,
    get_i32: "fmi3GetInt32" => unsafe extern "C" fn(Comp, *const u32, usize, *mut i32, usize) -> c_int,
    set_i32: "fmi3SetInt32" => unsafe extern "C" fn(Comp, *const u32, usize, *const i32, usize) -> c_int,
    get_bool: "fmi3GetBoolean" => unsafe extern "C" fn(Comp, *const u32, usize, *mut bool, usize) -> c_int,
    set_bool: "fmi3SetBoolean" => unsafe extern "C" fn(Comp, *const u32, usize, *const bool, usize) -> c_int,
    enter_event_mode: "fmi3EnterEventMode" => unsafe extern "C" fn(Comp) -> c_int,
    update_discrete: "fmi3UpdateDiscreteStates" => unsafe extern "C" fn(Comp, *mut bool, *mut bool, *mut bool, *mut bool, *mut bool, *mut f64) -> c_int,
});
table!(Fmi3Cs {
    instantiate: "fmi3InstantiateCoSimulation" => unsafe extern "C" fn(*const c_char, *const c_char, *const c_char, bool, bool, bool, bool, *const u32, usize, *mut c_void, Option<F3Log>, *const c_void) -> Comp,
    do_step: "fmi3DoStep" => unsafe extern "C" fn(Comp, f64, f64, bool, *mut bool, *mut bool, *mut bool, *mut f64) -> c_int,
});
table!(Fmi3Me {
    instantiate: "fmi3InstantiateModelExchange" => unsafe extern "C" fn(*const c_char, *const c_char, *const c_char, bool, bool, *mut c_void, Option<F3Log>) -> Comp,
    enter_continuous: "fmi3EnterContinuousTimeMode" => unsafe extern "C" fn(Comp) -> c_int,
    completed_step: "fmi3CompletedIntegratorStep" => unsafe extern "C" fn(Comp, bool, *mut bool, *mut bool) -> c_int,
    set_time: "fmi3SetTime" => unsafe extern "C" fn(Comp, f64) -> c_int,
    set_states: "fmi3SetContinuousStates" => unsafe extern "C" fn(Comp, *const f64, usize) -> c_int,
    get_derivatives: "fmi3GetContinuousStateDerivatives" => unsafe extern "C" fn(Comp, *mut f64, usize) -> c_int,
    get_indicators: "fmi3GetEventIndicators" => unsafe extern "C" fn(Comp, *mut f64, usize) -> c_int,
    get_states: "fmi3GetContinuousStates" => unsafe extern "C" fn(Comp, *mut f64, usize) -> c_int,
});

enum Api {
    V2 {
        c: Fmi2,
        cs: Option<Fmi2Cs>,
        me: Option<Fmi2Me>,
        /// `fmi2GetBooleanStatus`, where the library has it: asked after a discarded step whether the FMU
        /// terminated.
        bool_status: Option<Fmi2BoolStatus>,
        _callbacks: Box<F2Callbacks>,
    },
    V3 {
        c: Fmi3,
        cs: Option<Fmi3Cs>,
        me: Option<Fmi3Me>,
    },
}

/// Variables of one type, for batched get/set calls: value references and their slots in a caller's list.
#[derive(Clone, Debug, Default)]
struct Group {
    vrs: Vec<u32>,
    slots: Vec<usize>,
}

/// A set of variables to get or set together, grouped by type once (so a call allocates nothing).
#[derive(Clone, Debug, Default)]
pub struct VarSet {
    f64s: Group,
    f32s: Group,
    i32s: Group,
    bools: Group,
    len: usize,
}

impl VarSet {
    /// The numeric variables `idx` (indices into the model description's variables), in that order.
    pub fn new(md: &ModelDescription, idx: &[usize]) -> VarSet {
        let mut s = VarSet {
            len: idx.len(),
            ..VarSet::default()
        };
        for (slot, &i) in idx.iter().enumerate() {
            let v = &md.variables[i];
            let g = match v.ty {
                VarType::Float64 => &mut s.f64s,
                VarType::Float32 => &mut s.f32s,
                VarType::Int32 => &mut s.i32s,
                VarType::Boolean => &mut s.bools,
                VarType::Other => continue,
            };
            g.vrs.push(v.vr);
            g.slots.push(slot);
        }
        s
    }

    /// Number of variables.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether empty.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
}

/// Converts the slots of `g` from `vals` into `buf`, then calls `f` with the value references and values
/// (0, no call, for an empty group).
fn set_group<T>(
    g: &Group,
    vals: &[f64],
    buf: &mut [T],
    conv: impl Fn(f64) -> T,
    f: impl FnOnce(&[u32], &[T]) -> c_int,
) -> c_int {
    if g.vrs.is_empty() {
        return 0;
    }
    for (k, &sl) in g.slots.iter().enumerate() {
        buf[k] = conv(vals[sl]);
    }
    f(&g.vrs, &buf[..g.vrs.len()])
}

/// Calls `f` to fill `buf` for the value references of `g`, then converts into the slots of `out`.
fn get_group<T: Copy>(
    g: &Group,
    out: &mut [f64],
    buf: &mut [T],
    conv: impl Fn(T) -> f64,
    f: impl FnOnce(&[u32], &mut [T]) -> c_int,
) -> c_int {
    if g.vrs.is_empty() {
        return 0;
    }
    let s = f(&g.vrs, &mut buf[..g.vrs.len()]);
    for (k, &sl) in g.slots.iter().enumerate() {
        out[sl] = conv(buf[k]);
    }
    s
}

/// A live FMU instance. Freed (after `fmiXTerminate` if initialised) when dropped.
pub struct Instance {
    api: Api,
    comp: Comp,
    fmu: String,
    log: Box<Log>,
    kind: Kind,
    initialized: bool,
    /// The worst status any call returned (Error: no more calls but FreeInstance; Fatal: none at all).
    worst: std::cell::Cell<c_int>,
    // Scratch for type conversions (sized at creation; no allocation per call).
    tf32: Vec<f32>,
    ti32: Vec<i32>,
    tbool: Vec<bool>,
    tf64: Vec<f64>,
    // Declared last: dropped after the instance is freed.
    _lib: Library,
}

// SAFETY: an instance is used by one thread at a time (the block wraps it in a Mutex); FMI allows calls
// from any thread as long as they are not concurrent on one instance.
unsafe impl Send for Instance {}

impl std::fmt::Debug for Instance {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Instance({}, {:?})", self.fmu, self.kind)
    }
}

/// Loads `library` and checks that it has every function `kind` of `md` needs (then unloads it).
pub fn check_library(md: &ModelDescription, library: &Path, kind: Kind) -> Result<(), FmiError> {
    let fmu = md.model_name.as_str();
    // SAFETY: loading a library runs its initialisers; an FMU's binary is code the user chose to run.
    let lib = unsafe { Library::new(library) }.map_err(|e| {
        FmiError::new(
            fmu,
            "dlopen",
            format!("cannot load {}: {e}", library.display()),
        )
    })?;
    match (md.version, kind) {
        (Version::V2, k) => {
            Fmi2::load(&lib, fmu)?;
            if k == Kind::CoSimulation {
                Fmi2Cs::load(&lib, fmu)?;
            } else {
                Fmi2Me::load(&lib, fmu)?;
            }
        }
        (Version::V3, k) => {
            Fmi3::load(&lib, fmu)?;
            if k == Kind::CoSimulation {
                Fmi3Cs::load(&lib, fmu)?;
            } else {
                Fmi3Me::load(&lib, fmu)?;
            }
        }
    }
    Ok(())
}

impl Instance {
    /// Loads `library` and instantiates `kind` of the FMU (`resources`: its unpacked resources directory).
    pub fn new(
        md: &ModelDescription,
        library: &Path,
        resources: &Path,
        kind: Kind,
        instance_name: &str,
        scratch: usize,
    ) -> Result<Instance, FmiError> {
        let fmu = md.model_name.clone();
        // SAFETY: loading a library runs its initialisers; an FMU's binary is code the user chose to run.
        let lib = unsafe { Library::new(library) }.map_err(|e| {
            FmiError::new(
                &fmu,
                "dlopen",
                format!("cannot load {}: {e}", library.display()),
            )
        })?;
        let log = Box::new(Log::default());
        let env = &*log as *const Log as *mut c_void;
        let name = CString::new(instance_name).unwrap_or_default();
        let token = CString::new(md.token.clone()).unwrap_or_default();
        let mut res = resources.display().to_string();
        let (api, comp) = match md.version {
            Version::V2 => {
                let c = Fmi2::load(&lib, &fmu)?;
                let (cs, me) = match kind {
                    Kind::CoSimulation => (Some(Fmi2Cs::load(&lib, &fmu)?), None),
                    Kind::ModelExchange => (None, Some(Fmi2Me::load(&lib, &fmu)?)),
                };
                let callbacks = Box::new(F2Callbacks {
                    logger: glide_fmi2_logger,
                    allocate: glide_fmi2_calloc,
                    free: glide_fmi2_free,
                    step_finished: None,
                    env,
                });
                if !res.ends_with('/') {
                    res.push('/');
                }
                let uri = CString::new(format!("file://{res}")).unwrap_or_default();
                let ty = if kind == Kind::ModelExchange { 0 } else { 1 };
                // SAFETY: arguments per fmi2Instantiate; the callbacks outlive the instance (kept in Api).
                let comp = unsafe {
                    (c.instantiate)(
                        name.as_ptr(),
                        ty,
                        token.as_ptr(),
                        uri.as_ptr(),
                        &*callbacks,
                        0,
                        1,
                    )
                };
                let bool_status = if cs.is_some() {
                    sym::<Fmi2BoolStatus>(&lib, &fmu, "fmi2GetBooleanStatus").ok()
                } else {
                    None
                };
                (
                    Api::V2 {
                        c,
                        cs,
                        me,
                        bool_status,
                        _callbacks: callbacks,
                    },
                    comp,
                )
            }
            Version::V3 => {
                let c = Fmi3::load(&lib, &fmu)?;
                let rp =
                    CString::new(format!("{}/", res.trim_end_matches('/'))).unwrap_or_default();
                match kind {
                    Kind::CoSimulation => {
                        let cs = Fmi3Cs::load(&lib, &fmu)?;
                        // SAFETY: arguments per fmi3InstantiateCoSimulation (no intermediate variables).
                        let comp = unsafe {
                            (cs.instantiate)(
                                name.as_ptr(),
                                token.as_ptr(),
                                rp.as_ptr(),
                                false,
                                true,
                                false,
                                false,
                                std::ptr::null(),
                                0,
                                env,
                                Some(fmi3_log),
                                std::ptr::null(),
                            )
                        };
                        (
                            Api::V3 {
                                c,
                                cs: Some(cs),
                                me: None,
                            },
                            comp,
                        )
                    }
                    Kind::ModelExchange => {
                        let me = Fmi3Me::load(&lib, &fmu)?;
                        // SAFETY: arguments per fmi3InstantiateModelExchange.
                        let comp = unsafe {
                            (me.instantiate)(
                                name.as_ptr(),
                                token.as_ptr(),
                                rp.as_ptr(),
                                false,
                                true,
                                env,
                                Some(fmi3_log),
                            )
                        };
                        (
                            Api::V3 {
                                c,
                                cs: None,
                                me: Some(me),
                            },
                            comp,
                        )
                    }
                }
            }
        };
        let func = match (md.version, kind) {
            (Version::V2, _) => "fmi2Instantiate",
            (Version::V3, Kind::CoSimulation) => "fmi3InstantiateCoSimulation",
            (Version::V3, Kind::ModelExchange) => "fmi3InstantiateModelExchange",
        };
        if comp.is_null() {
            let lines = log.lines();
            return Err(
                FmiError::new(&fmu, func, "returned no instance".to_string()).with_log(lines),
            );
        }
        Ok(Instance {
            api,
            comp,
            fmu,
            log,
            kind,
            initialized: false,
            worst: std::cell::Cell::new(0),
            tf32: vec![0.0; scratch],
            ti32: vec![0; scratch],
            tbool: vec![false; scratch],
            tf64: vec![0.0; scratch],
            _lib: lib,
        })
    }

    fn check(&self, func: &'static str, status: c_int) -> Result<(), FmiError> {
        if status > self.worst.get() {
            self.worst.set(status);
        }
        if status <= 1 {
            Ok(())
        } else {
            Err(
                FmiError::new(&self.fmu, func, format!("returned {}", status_name(status)))
                    .with_status(status)
                    .with_log(self.log.lines()),
            )
        }
    }

    /// The log messages so far.
    pub fn log(&self) -> Vec<String> {
        self.log.lines()
    }

    /// Enters initialisation mode (FMI 2: after `fmi2SetupExperiment`).
    pub fn enter_initialization(
        &mut self,
        start: f64,
        stop: Option<f64>,
        tol: Option<f64>,
    ) -> Result<(), FmiError> {
        let c = self.comp;
        match &self.api {
            Api::V2 { c: f, .. } => {
                // SAFETY: live instance.
                let s = unsafe {
                    (f.setup_experiment)(
                        c,
                        tol.is_some() as c_int,
                        tol.unwrap_or(0.0),
                        start,
                        stop.is_some() as c_int,
                        stop.unwrap_or(0.0),
                    )
                };
                self.check("fmi2SetupExperiment", s)?;
                // SAFETY: live instance.
                let s = unsafe { (f.enter_init)(c) };
                self.check("fmi2EnterInitializationMode", s)
            }
            Api::V3 { c: f, .. } => {
                // SAFETY: live instance.
                let s = unsafe {
                    (f.enter_init)(
                        c,
                        tol.is_some(),
                        tol.unwrap_or(0.0),
                        start,
                        stop.is_some(),
                        stop.unwrap_or(0.0),
                    )
                };
                self.check("fmi3EnterInitializationMode", s)
            }
        }
    }

    /// Leaves initialisation mode.
    pub fn exit_initialization(&mut self) -> Result<(), FmiError> {
        let c = self.comp;
        let (s, f) = match &self.api {
            // SAFETY: live instance.
            Api::V2 { c: f, .. } => (unsafe { (f.exit_init)(c) }, "fmi2ExitInitializationMode"),
            // SAFETY: live instance.
            Api::V3 { c: f, .. } => (unsafe { (f.exit_init)(c) }, "fmi3ExitInitializationMode"),
        };
        self.check(f, s)?;
        self.initialized = true;
        Ok(())
    }

    /// Sets `vals[k]` for the k-th variable of `set` (booleans: non-zero is true; integers rounded).
    pub fn set(&mut self, set: &VarSet, vals: &[f64]) -> Result<(), FmiError> {
        let Instance {
            api,
            comp,
            tf64,
            tf32,
            ti32,
            tbool,
            ..
        } = self;
        let c = *comp;
        // SAFETY (every call below): the value-reference and value slices have the same length, and the
        // instance is live; FMI 3 passes scalars, so nValues equals nvr.
        let calls: [(c_int, &'static str); 4] = match api {
            Api::V2 { c: f, .. } => [
                (
                    set_group(
                        &set.f64s,
                        vals,
                        tf64,
                        |x| x,
                        |v, b| unsafe { (f.set_real)(c, v.as_ptr(), v.len(), b.as_ptr()) },
                    ),
                    "fmi2SetReal",
                ),
                (
                    set_group(
                        &set.i32s,
                        vals,
                        ti32,
                        |x| x.round() as i32,
                        |v, b| unsafe { (f.set_integer)(c, v.as_ptr(), v.len(), b.as_ptr()) },
                    ),
                    "fmi2SetInteger",
                ),
                (
                    set_group(
                        &set.bools,
                        vals,
                        ti32,
                        |x| (x != 0.0) as i32,
                        |v, b| unsafe { (f.set_boolean)(c, v.as_ptr(), v.len(), b.as_ptr()) },
                    ),
                    "fmi2SetBoolean",
                ),
                (0, ""),
            ],
            Api::V3 { c: f, .. } => [
                (
                    set_group(
                        &set.f64s,
                        vals,
                        tf64,
                        |x| x,
                        |v, b| unsafe { (f.set_f64)(c, v.as_ptr(), v.len(), b.as_ptr(), b.len()) },
                    ),
                    "fmi3SetFloat64",
                ),
                (
                    set_group(
                        &set.f32s,
                        vals,
                        tf32,
                        |x| x as f32,
                        |v, b| unsafe { (f.set_f32)(c, v.as_ptr(), v.len(), b.as_ptr(), b.len()) },
                    ),
                    "fmi3SetFloat32",
                ),
                (
                    set_group(
                        &set.i32s,
                        vals,
                        ti32,
                        |x| x.round() as i32,
                        |v, b| unsafe { (f.set_i32)(c, v.as_ptr(), v.len(), b.as_ptr(), b.len()) },
                    ),
                    "fmi3SetInt32",
                ),
                (
                    set_group(
                        &set.bools,
                        vals,
                        tbool,
                        |x| x != 0.0,
                        |v, b| unsafe { (f.set_bool)(c, v.as_ptr(), v.len(), b.as_ptr(), b.len()) },
                    ),
                    "fmi3SetBoolean",
                ),
            ],
        };
        self.check_worst(&calls, "set")
    }

    /// Gets the variables of `set` into `out` (booleans as 0/1).
    pub fn get(&mut self, set: &VarSet, out: &mut [f64]) -> Result<(), FmiError> {
        let Instance {
            api,
            comp,
            tf64,
            tf32,
            ti32,
            tbool,
            ..
        } = self;
        let c = *comp;
        // SAFETY (every call below): as in `set`, with buffers the FMU writes.
        let calls: [(c_int, &'static str); 4] = match api {
            Api::V2 { c: f, .. } => [
                (
                    get_group(
                        &set.f64s,
                        out,
                        tf64,
                        |x| x,
                        |v, b| unsafe { (f.get_real)(c, v.as_ptr(), v.len(), b.as_mut_ptr()) },
                    ),
                    "fmi2GetReal",
                ),
                (
                    get_group(
                        &set.i32s,
                        out,
                        ti32,
                        |x| x as f64,
                        |v, b| unsafe { (f.get_integer)(c, v.as_ptr(), v.len(), b.as_mut_ptr()) },
                    ),
                    "fmi2GetInteger",
                ),
                (
                    get_group(
                        &set.bools,
                        out,
                        ti32,
                        |x| (x != 0) as i32 as f64,
                        |v, b| unsafe { (f.get_boolean)(c, v.as_ptr(), v.len(), b.as_mut_ptr()) },
                    ),
                    "fmi2GetBoolean",
                ),
                (0, ""),
            ],
            Api::V3 { c: f, .. } => [
                (
                    get_group(
                        &set.f64s,
                        out,
                        tf64,
                        |x| x,
                        |v, b| unsafe {
                            (f.get_f64)(c, v.as_ptr(), v.len(), b.as_mut_ptr(), b.len())
                        },
                    ),
                    "fmi3GetFloat64",
                ),
                (
                    get_group(
                        &set.f32s,
                        out,
                        tf32,
                        |x| x as f64,
                        |v, b| unsafe {
                            (f.get_f32)(c, v.as_ptr(), v.len(), b.as_mut_ptr(), b.len())
                        },
                    ),
                    "fmi3GetFloat32",
                ),
                (
                    get_group(
                        &set.i32s,
                        out,
                        ti32,
                        |x| x as f64,
                        |v, b| unsafe {
                            (f.get_i32)(c, v.as_ptr(), v.len(), b.as_mut_ptr(), b.len())
                        },
                    ),
                    "fmi3GetInt32",
                ),
                (
                    get_group(
                        &set.bools,
                        out,
                        tbool,
                        |x| x as i32 as f64,
                        |v, b| unsafe {
                            (f.get_bool)(c, v.as_ptr(), v.len(), b.as_mut_ptr(), b.len())
                        },
                    ),
                    "fmi3GetBoolean",
                ),
            ],
        };
        self.check_worst(&calls, "get")
    }

    /// The worst status of several calls, checked against the function that returned it.
    fn check_worst(
        &self,
        calls: &[(c_int, &'static str)],
        what: &'static str,
    ) -> Result<(), FmiError> {
        match calls.iter().copied().max_by_key(|c| c.0) {
            Some((s, f)) if s > 0 => self.check(f, s),
            _ => self.check(what, 0),
        }
    }

    /// Co-simulation: one communication step from `t` by `h`.
    pub fn do_step(&mut self, t: f64, h: f64) -> Result<(), FmiError> {
        let c = self.comp;
        match &self.api {
            Api::V2 {
                cs: Some(f),
                bool_status,
                ..
            } => {
                // SAFETY: live, initialised co-simulation instance.
                let s = unsafe { (f.do_step)(c, t, h, 1) };
                if s == 2
                    && let Some(get) = bool_status
                {
                    // Discard: the FMU may have terminated (fmi2Terminated), which ends the run there.
                    let mut term: c_int = 0;
                    // SAFETY: live instance; the out-pointer is a valid local.
                    let q = unsafe { get(c, FMI2_TERMINATED, &mut term) };
                    if q <= 1 && term != 0 {
                        return Err(FmiError::terminate_request(&self.fmu, "fmi2DoStep"));
                    }
                }
                self.check("fmi2DoStep", s)
            }
            Api::V3 { cs: Some(f), .. } => {
                let (mut ev, mut term, mut early, mut last) = (false, false, false, t);
                // SAFETY: live instance; the out-pointers are valid locals.
                let s = unsafe {
                    (f.do_step)(c, t, h, true, &mut ev, &mut term, &mut early, &mut last)
                };
                self.check("fmi3DoStep", s)?;
                if term {
                    return Err(FmiError::terminate_request(&self.fmu, "fmi3DoStep"));
                }
                Ok(())
            }
            _ => Err(FmiError::new(
                &self.fmu,
                "doStep",
                "not a co-simulation instance".into(),
            )),
        }
    }

    /// Model exchange: time.
    pub fn set_time(&mut self, t: f64) -> Result<(), FmiError> {
        let c = self.comp;
        match &self.api {
            // SAFETY: live ME instance.
            Api::V2 { me: Some(f), .. } => self.check("fmi2SetTime", unsafe { (f.set_time)(c, t) }),
            // SAFETY: live ME instance.
            Api::V3 { me: Some(f), .. } => self.check("fmi3SetTime", unsafe { (f.set_time)(c, t) }),
            _ => Err(self.not_me()),
        }
    }

    fn not_me(&self) -> FmiError {
        FmiError::new(
            &self.fmu,
            "model exchange",
            "not a model-exchange instance".into(),
        )
    }

    /// Model exchange: continuous states.
    pub fn set_states(&mut self, x: &[f64]) -> Result<(), FmiError> {
        let c = self.comp;
        match &self.api {
            // SAFETY: x has x.len() elements.
            Api::V2 { me: Some(f), .. } => self.check("fmi2SetContinuousStates", unsafe {
                (f.set_states)(c, x.as_ptr(), x.len())
            }),
            // SAFETY: as above.
            Api::V3 { me: Some(f), .. } => self.check("fmi3SetContinuousStates", unsafe {
                (f.set_states)(c, x.as_ptr(), x.len())
            }),
            _ => Err(self.not_me()),
        }
    }

    /// Model exchange: state derivatives.
    pub fn derivatives(&mut self, dx: &mut [f64]) -> Result<(), FmiError> {
        self.me_vector(Vector::Derivatives, dx)
    }

    /// Model exchange: event indicators.
    pub fn indicators(&mut self, z: &mut [f64]) -> Result<(), FmiError> {
        self.me_vector(Vector::Indicators, z)
    }

    /// Model exchange: the FMU's continuous states.
    pub fn states(&mut self, x: &mut [f64]) -> Result<(), FmiError> {
        self.me_vector(Vector::States, x)
    }

    /// One of the model-exchange functions that fill a vector (the same signature in FMI 2 and 3).
    fn me_vector(&mut self, which: Vector, out: &mut [f64]) -> Result<(), FmiError> {
        type Fill = unsafe extern "C" fn(Comp, *mut f64, usize) -> c_int;
        let (f, name): (Fill, &'static str) = match (&self.api, which) {
            (Api::V2 { me: Some(f), .. }, Vector::Derivatives) => {
                (f.get_derivatives, "fmi2GetDerivatives")
            }
            (Api::V2 { me: Some(f), .. }, Vector::Indicators) => {
                (f.get_indicators, "fmi2GetEventIndicators")
            }
            (Api::V2 { me: Some(f), .. }, Vector::States) => {
                (f.get_states, "fmi2GetContinuousStates")
            }
            (Api::V3 { me: Some(f), .. }, Vector::Derivatives) => {
                (f.get_derivatives, "fmi3GetContinuousStateDerivatives")
            }
            (Api::V3 { me: Some(f), .. }, Vector::Indicators) => {
                (f.get_indicators, "fmi3GetEventIndicators")
            }
            (Api::V3 { me: Some(f), .. }, Vector::States) => {
                (f.get_states, "fmi3GetContinuousStates")
            }
            _ => return Err(self.not_me()),
        };
        // SAFETY: live model-exchange instance; `out` has `out.len()` elements.
        let s = unsafe { f(self.comp, out.as_mut_ptr(), out.len()) };
        self.check(name, s)
    }

    /// Model exchange: enters event mode (after initialisation the instance already is in it).
    pub fn enter_event_mode(&mut self) -> Result<(), FmiError> {
        let c = self.comp;
        match &self.api {
            // SAFETY: live instance.
            Api::V2 { me: Some(f), .. } => {
                self.check("fmi2EnterEventMode", unsafe { (f.enter_event_mode)(c) })
            }
            // SAFETY: live instance.
            Api::V3 { c: f, .. } => {
                self.check("fmi3EnterEventMode", unsafe { (f.enter_event_mode)(c) })
            }
            _ => Err(self.not_me()),
        }
    }

    /// Model exchange, in event mode: iterates `newDiscreteStates` / `updateDiscreteStates` until the FMU
    /// needs no more, then enters continuous-time mode. Returns whether the continuous states changed and
    /// the next time event.
    pub fn event_iteration(&mut self) -> Result<EventResult, FmiError> {
        let c = self.comp;
        let mut out = EventResult::default();
        for _ in 0..1000 {
            let (again, term, changed, next) = match &self.api {
                Api::V2 { me: Some(f), .. } => {
                    let mut info = F2EventInfo::default();
                    // SAFETY: live instance in event mode; info is a valid local.
                    let s = unsafe { (f.new_discrete_states)(c, &mut info) };
                    self.check("fmi2NewDiscreteStates", s)?;
                    (
                        info.new_discrete_states_needed != 0,
                        info.terminate_simulation != 0,
                        info.values_changed != 0,
                        (info.next_event_time_defined != 0).then_some(info.next_event_time),
                    )
                }
                Api::V3 { c: f, .. } => {
                    let (mut need, mut term, mut nom, mut val, mut def, mut t) =
                        (false, false, false, false, false, 0.0);
                    // SAFETY: live instance in event mode; out-pointers are valid locals.
                    let s = unsafe {
                        (f.update_discrete)(
                            c, &mut need, &mut term, &mut nom, &mut val, &mut def, &mut t,
                        )
                    };
                    self.check("fmi3UpdateDiscreteStates", s)?;
                    (need, term, val, def.then_some(t))
                }
                _ => return Err(self.not_me()),
            };
            if term {
                return Err(FmiError::terminate_request(&self.fmu, "event iteration"));
            }
            out.states_changed |= changed;
            out.next_time = next;
            if !again {
                let (s, func) = match &self.api {
                    // SAFETY: live instance in event mode.
                    Api::V2 { me: Some(f), .. } => (
                        unsafe { (f.enter_continuous)(c) },
                        "fmi2EnterContinuousTimeMode",
                    ),
                    // SAFETY: live instance in event mode.
                    Api::V3 { me: Some(f), .. } => (
                        unsafe { (f.enter_continuous)(c) },
                        "fmi3EnterContinuousTimeMode",
                    ),
                    _ => return Err(self.not_me()),
                };
                self.check(func, s)?;
                return Ok(out);
            }
        }
        Err(FmiError::new(
            &self.fmu,
            "event iteration",
            "did not converge in 1000 iterations".into(),
        ))
    }

    /// Model exchange: after an accepted step; returns whether the FMU asks for event mode now.
    pub fn completed_step(&mut self) -> Result<bool, FmiError> {
        let c = self.comp;
        let (enter, term) = match &self.api {
            Api::V2 { me: Some(f), .. } => {
                let (mut e, mut t) = (0, 0);
                // SAFETY: live instance; out-pointers are valid locals.
                let s = unsafe { (f.completed_step)(c, 1, &mut e, &mut t) };
                self.check("fmi2CompletedIntegratorStep", s)?;
                (e != 0, t != 0)
            }
            Api::V3 { me: Some(f), .. } => {
                let (mut e, mut t) = (false, false);
                // SAFETY: as above.
                let s = unsafe { (f.completed_step)(c, true, &mut e, &mut t) };
                self.check("fmi3CompletedIntegratorStep", s)?;
                (e, t)
            }
            _ => return Err(self.not_me()),
        };
        if term {
            return Err(FmiError::terminate_request(
                &self.fmu,
                "completedIntegratorStep",
            ));
        }
        Ok(enter)
    }

    /// The interface in use.
    pub fn kind(&self) -> Kind {
        self.kind
    }
}

/// The vectors a model-exchange FMU fills.
#[derive(Clone, Copy, Debug)]
enum Vector {
    Derivatives,
    Indicators,
    States,
}

/// What an event iteration found.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EventResult {
    /// The continuous states were reinitialised.
    pub states_changed: bool,
    /// The next time event, if any.
    pub next_time: Option<f64>,
}

impl Drop for Instance {
    fn drop(&mut self) {
        let c = self.comp;
        let worst = self.worst.get();
        // After Fatal the standard allows no call at all (the instance is leaked, not crashed); after Error
        // (or Discard) only FreeInstance; otherwise Terminate (once initialised), then FreeInstance.
        if worst >= 4 {
            return;
        }
        let terminate = self.initialized && worst <= 1;
        // SAFETY: live instance, freed exactly once.
        unsafe {
            match &self.api {
                Api::V2 { c: f, .. } => {
                    if terminate {
                        (f.terminate)(c);
                    }
                    (f.free_instance)(c);
                }
                Api::V3 { c: f, .. } => {
                    if terminate {
                        (f.terminate)(c);
                    }
                    (f.free_instance)(c);
                }
            }
        }
    }
}
