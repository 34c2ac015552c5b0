//! Reading recordings back with Rerun's own reader: the pinned 0.36.3 viewer's store (`re_entity_db`'s
//! `StoreBundle` decodes the file into an `EntityDb` per store, as the viewer loads a file; its chunk store
//! and latest-at query cache are what the views draw from): entity paths and archetypes, rows per timeline,
//! component values, and the robot's joints composed into link poses.
//!
//! Not Rerun's `dataframe` feature: the SDK rbrps ships already holds this reader, so the tests build no
//! second configuration of Rerun's crates.

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};
use rbrps::kinematics::Pose;
use rbrps::model::{BUILTIN_URDF, RobotModel};
use rerun::external::re_entity_db::external::re_chunk_store::ChunkStore;
use rerun::external::re_entity_db::{EntityDb, LogSource, StoreBundle};
use rerun::{Component, ComponentDescriptor, TimelineName};
use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

pub type Engine = EntityDb;

/// Every store of an `.rrd` file, decoded as the viewer decodes a file it opens.
fn bundle(path: &Path) -> StoreBundle {
    let file = std::fs::File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    StoreBundle::from_rrd(std::io::BufReader::new(file), &LogSource::File { path: path.to_owned() })
        .expect("Rerun 0.36.3 reads the file")
}

/// The store of the file's recording (or of its blueprint).
fn store_of(path: &Path, recording: bool) -> (Engine, StoreBundle) {
    let mut stores = bundle(path);
    let id = stores
        .entity_dbs()
        .find(|db| db.store_id().is_recording() == recording)
        .unwrap_or_else(|| panic!("no {} store", if recording { "recording" } else { "blueprint" }))
        .store_id()
        .clone();
    (stores.remove(&id).expect("the store just found"), stores)
}

/// The recording store of an `.rrd` file, and whether a blueprint came with it.
pub fn load(path: &Path) -> (Engine, bool) {
    let (engine, rest) = store_of(path, true);
    let blueprint = rest.entity_dbs().any(|db| !db.store_id().is_recording());
    (engine, blueprint)
}

/// Entity path → the archetypes logged on it (short names, e.g. `Cylinders3D`).
pub fn archetypes(engine: &Engine) -> BTreeMap<String, BTreeSet<String>> {
    let mut out: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    with_store(engine, |store| {
        for c in store.schema().chunk_column_descriptors().components {
            let arch = c.archetype.map(|a| a.short_name().to_string()).unwrap_or_default();
            out.entry(c.entity_path.to_string()).or_default().insert(arch);
        }
    });
    out
}

pub fn with_store<R>(engine: &Engine, f: impl FnOnce(&ChunkStore) -> R) -> R {
    f(engine.storage_engine().store())
}

/// Rows of `entity` on `timeline`: the distinct times it has data at (a dataframe query's rows on that
/// index).
pub fn rows(engine: &Engine, timeline: &'static str, entity: &str) -> u64 {
    let timeline = TimelineName::from(timeline);
    with_store(engine, |store| {
        let mut times = BTreeSet::new();
        for c in store.iter_physical_chunks().filter(|c| c.entity_path().to_string() == entity) {
            if let Some(column) = c.timelines().get(&timeline) {
                times.extend(column.times_raw().iter().copied());
            }
        }
        times.len() as u64
    })
}

pub fn assert_has(map: &BTreeMap<String, BTreeSet<String>>, entity: &str, archetype: &str) {
    let found = map.get(entity).unwrap_or_else(|| panic!("no entity {entity}; entities: {:?}", map.keys()));
    assert!(found.contains(archetype), "{entity} has {found:?}, not {archetype}");
}

/// Every batch of component `C` logged on `entity` (static and temporal), in store order.
pub fn batches<C: Component + Clone>(
    engine: &Engine,
    entity: &str,
    descriptor: ComponentDescriptor,
) -> Vec<Vec<C>> {
    with_store(engine, |store| {
        store
            .iter_physical_chunks()
            .filter(|c| c.entity_path().to_string() == entity)
            .flat_map(|c| c.iter_component::<C>(descriptor.component).map(|b| b.to_vec()).collect::<Vec<_>>())
            .collect()
    })
}

/// Component `C` on `entity` by time (ns) on `timeline`: one batch per time (the last one logged there).
pub fn by_time<C: Component + Clone>(
    engine: &Engine,
    entity: &str,
    timeline: &'static str,
    descriptor: ComponentDescriptor,
) -> BTreeMap<i64, Vec<C>> {
    with_store(engine, |store| {
        let mut out = BTreeMap::new();
        for c in store.iter_physical_chunks().filter(|c| c.entity_path().to_string() == entity) {
            let times = c.iter_component_indices(TimelineName::from(timeline), descriptor.component);
            for ((t, _), batch) in times.zip(c.iter_component::<C>(descriptor.component)) {
                out.insert(t.as_i64(), batch.to_vec());
            }
        }
        out
    })
}

/// A `Transform3D` as logged (f32), in f64.
#[derive(Debug, Clone)]
pub struct Logged {
    pub parent: String,
    pub child: String,
    pub pose: Isometry3<f64>,
}

/// The transforms on `entity`: by time on `timeline` (static ones under `i64::MIN`, several per entity).
pub fn transforms(engine: &Engine, entity: &str, timeline: &'static str) -> BTreeMap<i64, Vec<Logged>> {
    use rerun::Transform3D as T;
    use rerun::components::{RotationQuat, TransformFrameId, Translation3D};
    let read = |m: BTreeMap<i64, Vec<Translation3D>>,
                q: BTreeMap<i64, Vec<RotationQuat>>,
                p: BTreeMap<i64, Vec<TransformFrameId>>,
                c: BTreeMap<i64, Vec<TransformFrameId>>| {
        m.into_iter()
            .map(|(t, ts)| {
                let rows = ts
                    .iter()
                    .zip(&q[&t])
                    .zip(p[&t].iter().zip(&c[&t]))
                    .map(|((tr, rq), (pa, ch))| Logged {
                        parent: pa.0.as_str().to_string(),
                        child: ch.0.as_str().to_string(),
                        pose: isometry(tr, rq),
                    })
                    .collect();
                (t, rows)
            })
            .collect()
    };
    read(
        by_time(engine, entity, timeline, T::descriptor_translation()),
        by_time(engine, entity, timeline, T::descriptor_quaternion()),
        by_time(engine, entity, timeline, T::descriptor_parent_frame()),
        by_time(engine, entity, timeline, T::descriptor_child_frame()),
    )
}

/// The static `Transform3D` rows of `entity` (the importer logs one row per joint on `/tf_static`).
pub fn static_transforms(engine: &Engine, entity: &str) -> Vec<Logged> {
    use rerun::Transform3D as T;
    use rerun::components::{RotationQuat, TransformFrameId, Translation3D};
    let tr: Vec<Vec<Translation3D>> = batches(engine, entity, T::descriptor_translation());
    let q: Vec<Vec<RotationQuat>> = batches(engine, entity, T::descriptor_quaternion());
    let p: Vec<Vec<TransformFrameId>> = batches(engine, entity, T::descriptor_parent_frame());
    let c: Vec<Vec<TransformFrameId>> = batches(engine, entity, T::descriptor_child_frame());
    (0..tr.len())
        .map(|i| Logged {
            parent: p[i][0].0.as_str().to_string(),
            child: c[i][0].0.as_str().to_string(),
            pose: isometry(&tr[i][0], &q[i][0]),
        })
        .collect()
}

fn isometry(t: &rerun::components::Translation3D, q: &rerun::components::RotationQuat) -> Isometry3<f64> {
    let [x, y, z] = t.0.0.map(f64::from);
    let [i, j, k, w] = q.0.0.map(f64::from);
    Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_quaternion(Quaternion::new(w, i, j, k)),
    )
}

/// The joint positions logged as `Scalars` beside the transforms, by time.
pub fn positions(engine: &Engine, entity: &str, timeline: &'static str) -> BTreeMap<i64, Vec<f64>> {
    by_time::<rerun::components::Scalar>(engine, entity, timeline, rerun::Scalars::descriptor_scalars())
        .into_iter()
        .map(|(t, v)| (t, v.iter().map(|s| s.0.0).collect()))
        .collect()
}

/// The entity queries of every view in the blueprint that came with the file (one string per view, its
/// lines `+ /path` or `- /path`).
pub fn blueprint_queries(path: &Path) -> Vec<String> {
    use rerun::external::re_sdk_types::blueprint::{archetypes::ViewContents, components::QueryExpression};
    let (engine, _) = store_of(path, false);
    let component = ViewContents::descriptor_query().component;
    with_store(&engine, |store| {
        store
            .iter_physical_chunks()
            .flat_map(|c| {
                c.iter_component::<QueryExpression>(component)
                    .map(|b| b.iter().map(|q| q.0.as_str().to_string()).collect::<Vec<_>>().join("\n"))
                    .collect::<Vec<_>>()
            })
            .collect()
    })
}

/// A URDF joint's transform in f64, written here from the URDF specification (not the library's code):
/// the origin (`rpy` fixed axes), then the rotation about or the translation along the axis.
fn urdf_joint(j: &urdf_rs::Joint, q: f64) -> Isometry3<f64> {
    let [x, y, z] = j.origin.xyz.0;
    let [r, p, w] = j.origin.rpy.0;
    let origin =
        Isometry3::from_parts(Translation3::new(x, y, z), UnitQuaternion::from_euler_angles(r, p, w));
    let axis = nalgebra::Unit::new_normalize(Vector3::from(j.axis.xyz.0));
    let motion = match j.joint_type {
        urdf_rs::JointType::Revolute => {
            Isometry3::from_parts(Translation3::identity(), UnitQuaternion::from_axis_angle(&axis, q))
        }
        urdf_rs::JointType::Prismatic => {
            Isometry3::from_parts(Translation3::from(axis.into_inner() * q), UnitQuaternion::identity())
        }
        _ => Isometry3::identity(),
    };
    origin * motion
}

fn pose_isometry(p: &Pose) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::from(p.translation),
        UnitQuaternion::from_rotation_matrix(&p.rotation),
    )
}

/// Checks, at every time of `timeline` on which the joints were logged, that each leg's tip (the lock, swing
/// and slide transforms composed from the base) meets its platform anchor (the floating joint, then the
/// anchor's fixed joint from `/tf_static`): within 1e-6 m for the logged transforms (Rerun stores them in
/// f32, whose resolution at 0.3 m is 3e-8 m), and within 1e-9 m for the logged f64 joint positions put
/// through the URDF's joints. Returns the number of frames checked.
pub fn check_loops(engine: &Engine, model: &RobotModel, timeline: &'static str) -> usize {
    let urdf = urdf_rs::read_from_string(BUILTIN_URDF).unwrap();
    let joint = |name: &str| urdf.joints.iter().find(|j| j.name == name).unwrap().clone();
    let entity = |name: &str| format!("/transforms/{name}");
    let platform = transforms(engine, &entity(&model.platform_joint), timeline);
    let platform_q = positions(engine, &entity(&model.platform_joint), timeline);
    assert!(!platform.is_empty(), "no platform rows on {timeline}");
    let tf_static = static_transforms(engine, "/tf_static");
    for (k, leg) in model.legs.iter().enumerate() {
        let anchor_joint = urdf.joints.iter().find(|j| j.child.link == leg.joints.anchor_link).unwrap();
        let anchor_f32 =
            tf_static.iter().find(|t| t.child == leg.joints.anchor_link).expect("the anchor's rest");
        let names = [&leg.joints.lock, &leg.joints.swing, &leg.joints.slide];
        let logged = names.map(|n| transforms(engine, &entity(n), timeline));
        let values = names.map(|n| positions(engine, &entity(n), timeline));
        for (t, p) in &platform {
            let chain = logged.iter().map(|l| l[t][0].pose).fold(Isometry3::identity(), |a, b| a * b);
            let anchor = p[0].pose * anchor_f32.pose;
            let gap = (chain.translation.vector - anchor.translation.vector).norm();
            assert!(
                gap < 1e-6,
                "leg {} at {t} ns on {timeline}: logged tip {gap:.2e} m from its anchor",
                k + 1
            );
            // The chain's frames are those of the URDF.
            for (l, n) in logged.iter().zip(names) {
                let j = joint(n);
                assert_eq!(
                    (l[t][0].parent.as_str(), l[t][0].child.as_str()),
                    (j.parent.link.as_str(), j.child.link.as_str())
                );
            }
            let q: Vec<f64> = values.iter().map(|v| v[t][0]).collect();
            let tip =
                names.iter().zip(&q).fold(Isometry3::identity(), |a, (n, q)| a * urdf_joint(&joint(n), *q));
            let pose = Pose::from_array(platform_q[t].clone().try_into().expect("x y z roll pitch yaw"));
            let anchor = pose_isometry(&pose) * urdf_joint(anchor_joint, 0.0);
            let gap = (tip.translation.vector - anchor.translation.vector).norm();
            assert!(
                gap < 1e-9,
                "leg {} at {t} ns on {timeline}: tip {gap:.2e} m from its anchor in f64",
                k + 1
            );
        }
    }
    platform.len()
}
