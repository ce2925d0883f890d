//! The crate's error type: one variant per module, each carrying that module's typed error.

/// Any error girth's library returns.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// Reading or validating a camera.
    #[error(transparent)]
    Camera(#[from] crate::camera::CameraError),
    /// Reading or writing images.
    #[error(transparent)]
    Io(#[from] crate::io::IoError),
    /// Segmenting an object.
    #[error(transparent)]
    Segment(#[from] crate::segment::SegmentError),
    /// Reading a gripper from a URDF.
    #[error(transparent)]
    Gripper(#[from] crate::gripper::GripperError),
    /// Reading a mesh file.
    #[error(transparent)]
    Mesh(#[from] crate::mesh::MeshError),
    /// Planning grasps: an option out of range, a mask the size of no depth map, a bad container box.
    #[error(transparent)]
    Collide(#[from] crate::collide::CollideError),
    /// Measuring an object.
    #[error(transparent)]
    Measure(#[from] crate::measure::MeasureError),
    /// Generating scenes.
    #[error(transparent)]
    Scene(#[from] crate::scene::SceneError),
    /// The end-to-end call.
    #[error(transparent)]
    Pipeline(#[from] crate::pipeline::PipelineError),
    /// Reading a CLUBS-layout scene.
    #[error(transparent)]
    Clubs(#[from] crate::io::clubs::ClubsError),
}

/// `Result` with girth's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;
