//! Loading a robot model: the URDF conversion (`model::urdf`, which knows no kinematics) followed by the
//! check that the loop closes at the home pose, which takes the inverse kinematics. These loaders are
//! `RobotModel`'s own constructors, defined here, above both the model and the kinematics, so that the model
//! imports nothing from the kinematics.

use super::inverse_position;
use crate::model::urdf::model_from_urdf;
use crate::model::{BUILTIN_URDF, BUILTIN_URDF_NAME, ModelError, ModelErrorKind, RobotModel};
use std::path::Path;

impl RobotModel {
    /// The default robot, `urdf/4rbrps.urdf` as embedded in the binary.
    ///
    /// ```
    /// use rbrps::model::RobotModel;
    /// let model = RobotModel::builtin();
    /// assert_eq!(model.legs.len(), 4);
    /// // Home: the platform 0.30 m above the base, every leg at mid-stroke.
    /// assert!((model.home.translation.z - 0.30).abs() < 1e-12);
    /// // A URDF of your own: the same checks, one-line errors that name the file.
    /// let broken = rbrps::model::BUILTIN_URDF.replace("<rbrps", "<not-rbrps");
    /// let e = RobotModel::from_urdf_str(&broken, "my.urdf").unwrap_err();
    /// assert!(e.to_string().starts_with("my.urdf"));
    /// ```
    pub fn builtin() -> Self {
        Self::from_urdf_str(BUILTIN_URDF, BUILTIN_URDF_NAME)
            .expect("the built-in URDF is checked by the test suite")
    }

    /// Loads a model from a URDF file.
    pub fn from_urdf_file(path: impl AsRef<Path>) -> Result<Self, ModelError> {
        let path = path.as_ref();
        let name = path.display().to_string();
        let text = crate::fsutil::read_text(path, crate::fsutil::FileKind::Urdf)
            .map_err(|e| ModelError { source_name: name.clone(), kind: ModelErrorKind::Io(e.to_string()) })?;
        // Meshes named relative to the URDF are resolved against its directory.
        let dir = path.parent().map(|d| if d.as_os_str().is_empty() { Path::new(".") } else { d });
        checked(model_from_urdf(&text, dir.map(Path::to_path_buf)), &name)
    }

    /// The model in the URDF file `path`, or the built-in one when there is none (what `--urdf` does).
    pub fn from_urdf_file_or_builtin(path: Option<impl AsRef<Path>>) -> Result<Self, ModelError> {
        path.map_or_else(|| Ok(Self::builtin()), Self::from_urdf_file)
    }

    /// Loads a model from URDF text; `source_name` names it in errors. Its `<visual>` meshes, if any, must
    /// have absolute paths (there is no file to resolve relative ones against): use
    /// [`RobotModel::from_urdf_file`] for a URDF beside its meshes.
    pub fn from_urdf_str(text: &str, source_name: &str) -> Result<Self, ModelError> {
        checked(model_from_urdf(text, None), source_name)
    }
}

/// A converted model whose loop closes at home, or the error named after its source.
fn checked(model: Result<RobotModel, ModelErrorKind>, source_name: &str) -> Result<RobotModel, ModelError> {
    let named = |kind| ModelError { source_name: source_name.to_string(), kind };
    let model = model.map_err(named)?;
    check_home_closes(&model).map_err(named)?;
    Ok(model)
}

/// The home pose must be reachable: every leg's tip meets its anchor within the joint ranges.
pub fn check_home_closes(model: &RobotModel) -> Result<(), ModelErrorKind> {
    let ik = inverse_position(model, &model.home);
    if ik.violations.is_empty() {
        return Ok(());
    }
    let list: Vec<String> = ik.violations.iter().map(|v| v.to_string()).collect();
    Err(ModelErrorKind::LoopNotClosed(list.join("; ")))
}
