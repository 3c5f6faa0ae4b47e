//! The viewer hook. The relay never knows about skeletons; the binary (`fba serve`) implements
//! [`Viewer`] with `fba-body` and hands it to the relay, which serves the static files at `/`,
//! each participant's body at its `body_url`, and a pose feed of [`Viewer::pose`] records.

use std::any::Any;
use std::sync::Arc;

use fba_core::BapFrame;

/// One participant's body as the viewer draws it.
#[derive(Clone)]
pub struct ViewerBody {
    /// A binary glTF (GLB) of the skinned body in its default posture.
    pub glb: Arc<Vec<u8>>,
    /// The bone names, in the order [`Viewer::pose`] writes their rotations.
    pub joints: Vec<String>,
    /// Whatever the implementation needs to compute poses for this body (its skeleton).
    pub handle: Arc<dyn Any + Send + Sync>,
}

/// What the relay needs from the binary to serve a browser viewer.
pub trait Viewer: Send + Sync + 'static {
    /// A static file of the viewer, by URL path (`/` is `index.html`): its bytes and MIME type,
    /// or `None` when there is no such file.
    fn asset(&self, path: &str) -> Option<(&'static [u8], &'static str)>;

    /// The body for a participant's BDP (the `.bdp.json` bytes it sent), or the default body
    /// for `None`. An `Err` is a message the relay reports to the participant; it then falls back
    /// to the default body.
    fn body(&self, bdp_json: Option<&[u8]>) -> Result<ViewerBody, String>;

    /// Appends the pose record of `frame` for `body`: little-endian f32 root translation
    /// x, y, z in metres, then one unit quaternion x, y, z, w per joint of `body.joints`, each
    /// the joint's rotation relative to its parent.
    fn pose(&self, body: &ViewerBody, frame: &BapFrame, out: &mut Vec<u8>);
}
