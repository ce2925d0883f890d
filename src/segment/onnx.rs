//! ONNX Runtime for the model backends: the shared library, loaded once per process, and
//! [`Model`], a loaded ONNX file with its signature read and checkable by name.
//!
//! girth links no ONNX Runtime at build time (`ort` with `load-dynamic`): the library is
//! `libonnxruntime.so.<version>` from the `onnxruntime` wheel on PyPI, which
//! `scripts/setup-onnxruntime` installs into the project's `.ort/` and whose path it prints.
//! It is found, in this order, from [`init_runtime`] (an explicit path) or the `ORT_DYLIB_PATH`
//! variable, and loaded the first time a model is loaded — never before, so everything that
//! uses no model works without it, and only loading a model fails, with a message saying how to
//! get it. ONNX Runtime allows one environment per process; it is kept here for the process's
//! lifetime, shared by every model and thread.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Mutex, OnceLock};

use ort::environment::Environment;
use ort::session::{Session, SessionInputValue};
use ort::value::{DynValue, TensorElementType, ValueType};

use super::SegmentError;

static ENV: OnceLock<Environment> = OnceLock::new();
static INIT: Mutex<()> = Mutex::new(());

/// Loads ONNX Runtime's shared library from `path` (a `libonnxruntime.so.<version>`), unless
/// one is loaded already (then this does nothing: a process keeps its first library).
///
/// Models load it themselves from `ORT_DYLIB_PATH`; call this to use another path.
pub fn init_runtime(path: &Path) -> Result<(), SegmentError> {
    environment_from(Some(path)).map(|_| ())
}

/// The process's ONNX Runtime environment, loading the library from `ORT_DYLIB_PATH` the first
/// time.
pub(crate) fn environment() -> Result<&'static Environment, SegmentError> {
    environment_from(None)
}

fn environment_from(path: Option<&Path>) -> Result<&'static Environment, SegmentError> {
    if let Some(e) = ENV.get() {
        return Ok(e);
    }
    let _guard = INIT.lock().unwrap_or_else(|p| p.into_inner());
    if let Some(e) = ENV.get() {
        return Ok(e);
    }
    let path: PathBuf = match path {
        Some(p) => p.to_path_buf(),
        None => std::env::var_os("ORT_DYLIB_PATH")
            .filter(|s| !s.is_empty())
            .map(PathBuf::from)
            .ok_or_else(|| SegmentError::Runtime {
                reason: "ORT_DYLIB_PATH is not set".into(),
            })?,
    };
    if !path.is_file() {
        return Err(SegmentError::Runtime {
            reason: format!("ORT_DYLIB_PATH={} is not a file", path.display()),
        });
    }
    // `init_from` returns an error (it does not panic) when dlopen fails or the version is too
    // old; a failed attempt leaves nothing behind, so a later call may try another path.
    let builder = ort::init_from(&path).map_err(|e| SegmentError::Runtime {
        reason: format!("cannot load {}: {e}", path.display()),
    })?;
    let env = builder
        .with_name("girth")
        .build()
        .map_err(|e| SegmentError::Runtime {
            reason: format!("cannot start {}: {e}", path.display()),
        })?;
    Ok(ENV.get_or_init(|| env))
}

/// One input or output of a model: its name, element type and shape (`-1` = dynamic).
#[derive(Debug, Clone, PartialEq)]
pub struct TensorInfo {
    /// The tensor's name.
    pub name: String,
    /// Element type; `None` for a non-tensor (sequence, map).
    pub dtype: Option<TensorElementType>,
    /// Dimensions, `-1` where dynamic.
    pub shape: Vec<i64>,
}

impl TensorInfo {
    fn from_outlet(name: &str, ty: &ValueType) -> Self {
        match ty {
            ValueType::Tensor { ty, shape, .. } => Self {
                name: name.to_string(),
                dtype: Some(*ty),
                shape: shape.to_vec(),
            },
            _ => Self {
                name: name.to_string(),
                dtype: None,
                shape: Vec::new(),
            },
        }
    }

    /// `[1,3,1024,1024]`-style text of the shape, `?` for dynamic dimensions.
    pub fn shape_text(&self) -> String {
        shape_text(&self.shape)
    }
}

/// `[1,3,1024,1024]`-style text of a shape, `?` for dynamic dimensions.
pub fn shape_text(shape: &[i64]) -> String {
    let dims: Vec<String> = shape
        .iter()
        .map(|d| {
            if *d < 0 {
                "?".to_string()
            } else {
                d.to_string()
            }
        })
        .collect();
    format!("[{}]", dims.join(","))
}

/// A loaded ONNX model: its session (behind a lock: ONNX Runtime's `run` takes `&mut`), its
/// file, its role in girth's messages and its signature.
pub struct Model {
    session: Mutex<Session>,
    /// The model file.
    pub path: PathBuf,
    /// What it is, for messages (`"SAM encoder"`, `"keypoint"`...).
    pub role: &'static str,
    /// Its inputs, in the model's order.
    pub inputs: Vec<TensorInfo>,
    /// Its outputs, in the model's order.
    pub outputs: Vec<TensorInfo>,
    /// The model's custom metadata (Ultralytics stores `task`, `kpt_shape`, `imgsz` there).
    pub metadata: HashMap<String, String>,
}

impl std::fmt::Debug for Model {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Model")
            .field("path", &self.path)
            .field("role", &self.role)
            .field("inputs", &self.inputs)
            .field("outputs", &self.outputs)
            .finish_non_exhaustive()
    }
}

/// Expected size of one dimension in a signature check.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dim {
    /// Must be this size (a dynamic dimension is accepted).
    Is(i64),
    /// Any size.
    Any,
}

impl Model {
    /// Loads `path` as the `role` model, with `threads` intra-op threads (`None`: ONNX
    /// Runtime's default, one per core).
    ///
    /// Errors name the file: missing, unreadable, not an ONNX model, or rejected by ONNX
    /// Runtime; and [`SegmentError::Runtime`] when the library is not available.
    pub fn load(
        path: &Path,
        role: &'static str,
        threads: Option<usize>,
    ) -> Result<Self, SegmentError> {
        let file_err = |reason: String| SegmentError::ModelFile {
            role,
            path: path.to_path_buf(),
            reason,
        };
        match std::fs::metadata(path) {
            Err(e) => return Err(file_err(format!("cannot read it: {e}"))),
            Ok(m) if m.is_dir() => return Err(file_err("is a folder, not an ONNX file".into())),
            Ok(m) if m.len() == 0 => return Err(file_err("is empty, not an ONNX model".into())),
            Ok(_) => {}
        }
        let env = environment()?;
        let mut builder = Session::builder(env).map_err(|e| file_err(e.to_string()))?;
        if let Some(n) = threads {
            builder = builder
                .with_intra_threads(n)
                .map_err(|e| file_err(e.to_string()))?;
        }
        let session = builder.commit_from_file(path).map_err(|e| {
            let msg = e.to_string();
            if msg.contains("Protobuf parsing failed") || msg.contains("INVALID_PROTOBUF") {
                file_err(format!("not an ONNX model (ONNX Runtime: {msg})"))
            } else {
                file_err(format!("ONNX Runtime cannot load it: {msg}"))
            }
        })?;
        let inputs = session
            .inputs()
            .iter()
            .map(|o| TensorInfo::from_outlet(o.name(), o.dtype()))
            .collect();
        let outputs = session
            .outputs()
            .iter()
            .map(|o| TensorInfo::from_outlet(o.name(), o.dtype()))
            .collect();
        let mut metadata = HashMap::new();
        if let Ok(meta) = session.metadata() {
            for k in meta.custom_keys().unwrap_or_default() {
                if let Some(v) = meta.custom(&k) {
                    metadata.insert(k, v);
                }
            }
        }
        Ok(Self {
            session: Mutex::new(session),
            path: path.to_path_buf(),
            role,
            inputs,
            outputs,
            metadata,
        })
    }

    /// The input called `name`.
    pub fn input(&self, name: &str) -> Option<&TensorInfo> {
        self.inputs.iter().find(|t| t.name == name)
    }

    /// The output called `name`.
    pub fn output(&self, name: &str) -> Option<&TensorInfo> {
        self.outputs.iter().find(|t| t.name == name)
    }

    /// Whether the model has an input or output called `name`.
    pub fn has(&self, name: &str) -> bool {
        self.input(name).is_some() || self.output(name).is_some()
    }

    /// A [`SegmentError::ModelSignature`] about `tensor` of this model.
    pub fn signature_error(
        &self,
        tensor: impl Into<String>,
        reason: impl Into<String>,
    ) -> SegmentError {
        SegmentError::ModelSignature {
            role: self.role,
            path: self.path.clone(),
            tensor: tensor.into(),
            reason: reason.into(),
        }
    }

    /// Checks that `t` (an input or output of this model; `kind` says which) is a float tensor
    /// of `want.len()` dimensions whose fixed sizes agree with `want`.
    pub fn check_tensor(
        &self,
        kind: &str,
        t: &TensorInfo,
        want: &[Dim],
    ) -> Result<(), SegmentError> {
        let what = format!("{kind} `{}`", t.name);
        let want_text = shape_text(
            &want
                .iter()
                .map(|d| match d {
                    Dim::Is(n) => *n,
                    Dim::Any => -1,
                })
                .collect::<Vec<_>>(),
        );
        match t.dtype {
            Some(TensorElementType::Float32) => {}
            Some(other) => {
                return Err(self
                    .signature_error(what, format!("is {other:?}, expected float32 {want_text}")));
            }
            None => return Err(self.signature_error(what, "is not a tensor")),
        }
        let fits = t.shape.len() == want.len()
            && t.shape.iter().zip(want).all(|(have, w)| match w {
                Dim::Is(n) => *have < 0 || have == n,
                Dim::Any => true,
            });
        if !fits {
            return Err(self.signature_error(
                what,
                format!("has shape {}, expected {want_text}", t.shape_text()),
            ));
        }
        Ok(())
    }

    /// Checks that the model has exactly the inputs `want` (names and shapes), naming what is
    /// missing or extra.
    pub fn check_inputs(&self, want: &[(&str, &[Dim])]) -> Result<(), SegmentError> {
        let names = |ts: &[TensorInfo]| {
            ts.iter()
                .map(|t| format!("`{}`", t.name))
                .collect::<Vec<_>>()
                .join(", ")
        };
        for (name, dims) in want {
            let Some(t) = self.input(name) else {
                return Err(self.signature_error(
                    format!("input `{name}`"),
                    format!("is missing (the model's inputs: {})", names(&self.inputs)),
                ));
            };
            self.check_tensor("input", t, dims)?;
        }
        if let Some(extra) = self
            .inputs
            .iter()
            .find(|t| !want.iter().any(|(n, _)| *n == t.name))
        {
            return Err(self.signature_error(
                format!("input `{}`", extra.name),
                format!(
                    "is not one girth can feed (expected {})",
                    want.iter()
                        .map(|(n, _)| format!("`{n}`"))
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            ));
        }
        Ok(())
    }

    /// Checks that the model has the outputs `want` (names and shapes; it may have others).
    pub fn check_outputs(&self, want: &[(&str, &[Dim])]) -> Result<(), SegmentError> {
        for (name, dims) in want {
            let Some(t) = self.output(name) else {
                return Err(self.signature_error(
                    format!("output `{name}`"),
                    format!(
                        "is missing (the model's outputs: {})",
                        self.outputs
                            .iter()
                            .map(|t| format!("`{}`", t.name))
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                ));
            };
            self.check_tensor("output", t, dims)?;
        }
        Ok(())
    }

    /// Runs the model on named inputs and returns its outputs by name.
    pub fn run(
        &self,
        inputs: Vec<(String, SessionInputValue<'_>)>,
    ) -> Result<HashMap<String, DynValue>, SegmentError> {
        let mut session = self.session.lock().unwrap_or_else(|p| p.into_inner());
        let out = session.run(inputs).map_err(|e| SegmentError::Inference {
            role: self.role,
            path: self.path.clone(),
            reason: e.to_string(),
        })?;
        Ok(out.into_iter().map(|(k, v)| (k.to_string(), v)).collect())
    }

    /// The float data and shape of output `name` in `outputs`, checked to have `rank` dimensions.
    pub fn extract<'a>(
        &self,
        outputs: &'a HashMap<String, DynValue>,
        name: &str,
        rank: usize,
    ) -> Result<(Vec<usize>, &'a [f32]), SegmentError> {
        let what = format!("output `{name}`");
        let v = outputs
            .get(name)
            .ok_or_else(|| self.signature_error(what.clone(), "was not produced"))?;
        let (shape, data) = v.try_extract_tensor::<f32>().map_err(|e| {
            self.signature_error(what.clone(), format!("is not a float tensor: {e}"))
        })?;
        if shape.len() != rank {
            return Err(self.signature_error(
                what,
                format!(
                    "came out as {}, expected {rank} dimensions",
                    shape_text(shape)
                ),
            ));
        }
        Ok((shape.iter().map(|d| *d as usize).collect(), data))
    }
}
