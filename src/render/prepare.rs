//! A scene's data loaded and resolved for a path: the mesh, its scalar and TF in
//! data values, the camera.

use crate::camera::Camera;
use crate::error::{Error, Result};
use crate::mesh::TetMesh;
use crate::optics::tf::TransferFunction;
use crate::scene::Scene;

/// The mesh, its scalar and TF, and the camera of a scene, loaded and resolved.
pub struct Prepared {
    pub mesh: std::sync::Arc<TetMesh>,
    pub scalar: Option<Vec<f64>>,
    pub scalar_range: [f64; 2],
    pub tf: TransferFunction,
    /// The longest edge of the mesh (of the whole, for a part): the length
    /// axis of the pre-integrated tables spans it.
    pub max_edge: f64,
    pub camera: Camera,
    /// Reading the mesh, less the first touch of its fresh memory.
    pub load_ms: f64,
    /// The first touch of the fresh memory its arrays took, where timed apart
    /// ([`crate::mem::backed_room`]: the adjacency's, the synthetic meshes').
    pub first_touch_ms: f64,
    /// What the report should say about the data and the TF.
    pub notes: Vec<String>,
}

pub fn prepare(scene: &Scene) -> Result<Prepared> {
    prepare_whole(scene).map(|(prep, _)| prep)
}

/// A scene's data as [`prepare`] makes it, and the [`Whole`] it was made with
/// (what the parts of the mesh take: rank 0 sends it to every rank).
pub fn prepare_whole(scene: &Scene) -> Result<(Prepared, Whole)> {
    // Checked when the scene is resolved too; the viewer's model key comes here.
    scene.model.require_isovalues(scene.isovalues.len())?;
    let (mesh, load_ms, touch_ms) = crate::mem::timed_apart(|| scene.source.load());
    let mesh = mesh?;
    mesh.check_drawable()?;
    let whole = Whole::of(scene, &mesh)?;
    let mut prep = prepare_part(scene, mesh, &whole, load_ms)?;
    prep.first_touch_ms = touch_ms;
    Ok((prep, whole))
}

/// What a part of a mesh (a rank's brick) must take from the whole so that its
/// image composites with the others': the scalar's range over the whole mesh
/// (the TF and the tables span it), its longest edge (the tables' `l` axis)
/// and the camera resolved for the whole; and the whole's bounds (where a
/// benchmark's turning cameras look from).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Whole {
    pub scalar_range: [f64; 2],
    pub max_edge: f64,
    pub camera: Camera,
    pub bounds: [f64; 6],
}

impl Whole {
    pub fn of(scene: &Scene, mesh: &TetMesh) -> Result<Whole> {
        let scalar_range = if scene.model.uses_scalar() {
            mesh.scalar_or_default(scene.scalar.as_deref())?.range()
        } else {
            [0.0, 1.0]
        };
        Ok(Whole {
            scalar_range,
            max_edge: mesh.max_edge_length(),
            camera: scene.camera.resolve(mesh),
            bounds: mesh.bounds(),
        })
    }
}

/// A scene's data for `mesh`, with the scalar range and camera of `whole`
/// (the mesh itself, or the mesh it is a part of).
pub fn prepare_part(scene: &Scene, mesh: TetMesh, whole: &Whole, load_ms: f64) -> Result<Prepared> {
    let (scalar, name) = if scene.model.uses_scalar() {
        let f = mesh.scalar_or_default(scene.scalar.as_deref())?;
        (Some(f.values.clone()), f.name.clone())
    } else {
        (None, String::new())
    };
    let scalar_range = whole.scalar_range;
    let (tf, mut notes) = scene.transfer_function(scalar_range);
    // A constant field: its tables span a range about the constant, like its TF.
    let scalar_range = match crate::scene::widened(scalar_range[0], scalar_range[1]) {
        Some((a, b)) if scene.model.uses_scalar() => {
            notes.push(format!(
                "'{name}' is constant ({}) over the mesh",
                scalar_range[0]
            ));
            [a, b]
        }
        _ => scalar_range,
    };
    check_optical_range(scene, &mesh, &tf)?;
    let analytic = scene.knobs.integration == Some(crate::knobs::Integration::Analytic);
    if scene.model.spec().table == crate::optics::TableKind::EmissionAbsorption
        && scene.path.gpu
        && !analytic
        && crate::optics::tables::volume_samples(&tf, scene.knobs.table)
    {
        notes.push(format!(
            "the transfer function's {} points are sampled at the volume table's {} scalars (a map of at most {} points is integrated exactly; --table raises it)",
            tf.points.len(),
            scene.knobs.table,
            scene.knobs.table
        ));
    }
    Ok(Prepared {
        mesh: std::sync::Arc::new(mesh),
        scalar,
        scalar_range,
        tf,
        max_edge: whole.max_edge,
        camera: whole.camera,
        load_ms,
        first_touch_ms: 0.0,
        notes,
    })
}

/// The largest emission or optical depth a ray may gather: beyond it an image
/// value (f32) or an integral would overflow.
pub const MAX_OPTICAL: f64 = 1e30;

/// Refuses a density and TF whose emission or optical depth along a ray through
/// this mesh could overflow (a finite image is promised, not an inf or NaN).
fn check_optical_range(scene: &Scene, mesh: &TetMesh, tf: &TransferFunction) -> Result<()> {
    if !scene.model.spec().uses_density {
        return Ok(());
    }
    let diameter = 2.0 * mesh.bounding_sphere().1;
    let strongest = tf.peak_emission();
    let reach = diameter * scene.density * strongest;
    if !(reach <= MAX_OPTICAL) {
        // The larger of the two factors is named first: a map whose opacity reaches
        // 1e30 is the map's fault, not the default density's.
        let (first, second) = if strongest > scene.density {
            ("the transfer function's opacity", "--density")
        } else {
            ("--density", "the transfer function's opacity")
        };
        return Err(Error::usage(format!(
            "{first}: with --density {} and the transfer function's opacity × colour up to {strongest:e}, a ray through the mesh (diameter {diameter:e}) gathers up to {reach:e}, beyond {MAX_OPTICAL:e}; lower {first} or {second}",
            crate::error::short(scene.density)
        )));
    }
    Ok(())
}
