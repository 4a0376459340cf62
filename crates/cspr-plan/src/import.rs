//! Robot import: CASPR model XML (`X_bodies.xml` + `X_cables.xml`) and
//! WireX robot files (`.wcrfx`) into the spec's `robot` object (platform
//! with mass and inertia about the centre of mass, cables with base,
//! attachment from the centre of mass, pulleys, tension limit). Pure: text
//! in, JSON out; the CLI reads and writes the files.
//!
//! Frames:
//! - CASPR measures cable attachments from the link's joint frame
//!   (`attachment_reference="joint"`) or from its centre of mass (`"com"`),
//!   and gives the centre of mass as `com_location` in the joint frame; cspr
//!   measures from the centre of mass, so `a = location − com_location` for
//!   joint-referenced cables. The inertia is about the centre of mass
//!   (`ref="com"`) or about the joint frame's origin (`ref="joint"`), moved
//!   to the centre of mass by the parallel-axis theorem
//!   `I_com = I_joint − m (|c|² 1 − c cᵀ)`.
//! - WireX gives the attachments (`<chain><platform x y z>`) in the platform
//!   frame and the centre of mass as `<centerofgravity>` in it:
//!   `a = platform − centerofgravity`; the inertia tensor is taken as about
//!   the centre of mass. A base's pulley is its `radius` with the swivel axis
//!   the base frame's z axis (third column of `a11…a33`), the cable entering
//!   at the base point along it (WireX's `doInverseKinematicsPulleyEx`).
//!
//! What cspr cannot represent is refused naming the element: several
//! links, cables that are not ideal (springs), cables through more than one
//! base and one platform point, joints other than 6-DOF spatial or 3-DOF
//! translational, WireX motion patterns other than 3R3T and 3T.

use nalgebra::{Matrix3, Vector3};
use roxmltree::{Document, Node};
use serde_json::{Value, json};
use std::fmt;

/// An imported robot: the spec's `robot` object, and notes for the user
/// (what was mapped how, what the spec must still say).
#[derive(Debug, Clone, PartialEq)]
pub struct Imported {
    pub robot: Value,
    pub notes: Vec<String>,
}

/// Why a model was not imported: the element and what is wrong with it.
#[derive(Debug, Clone, PartialEq)]
pub struct ImportError {
    /// The element, as a path of tags with their identifying attribute,
    /// e.g. `cables/cable_set[original]/cable_ideal[3]/attachments`.
    pub element: String,
    pub message: String,
}

impl fmt::Display for ImportError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.element.is_empty() {
            write!(f, "{}", self.message)
        } else {
            write!(f, "at <{}>: {}", self.element, self.message)
        }
    }
}

impl std::error::Error for ImportError {}

fn fail<T>(node: Option<Node>, message: impl Into<String>) -> Result<T, ImportError> {
    Err(ImportError {
        element: node.map(element_path).unwrap_or_default(),
        message: message.into(),
    })
}

/// `a/b[id]/c`: the tags from the root, each with its `id`, `num` or `name`.
fn element_path(node: Node) -> String {
    let mut parts: Vec<String> = node
        .ancestors()
        .filter(|n| n.is_element())
        .map(|n| {
            let tag = n.tag_name().name();
            match ["id", "num", "name"].iter().find_map(|a| n.attribute(*a)) {
                Some(id) => format!("{tag}[{id}]"),
                None => tag.to_string(),
            }
        })
        .collect();
    parts.reverse();
    parts.join("/")
}

fn parse<'a>(text: &'a str, what: &str) -> Result<Document<'a>, ImportError> {
    Document::parse(text).map_err(|e| ImportError {
        element: String::new(),
        message: format!("not well-formed XML ({what}): {e}"),
    })
}

fn children<'a, 'i>(node: Node<'a, 'i>, tag: &'a str) -> impl Iterator<Item = Node<'a, 'i>> + 'a {
    node.children()
        .filter(move |n| n.is_element() && n.tag_name().name() == tag)
}

fn child<'a, 'i>(node: Node<'a, 'i>, tag: &str) -> Result<Node<'a, 'i>, ImportError> {
    match node
        .children()
        .find(|n| n.is_element() && n.tag_name().name() == tag)
    {
        Some(c) => Ok(c),
        None => fail(Some(node), format!("missing <{tag}>")),
    }
}

fn number(node: Node, text: &str, what: &str) -> Result<f64, ImportError> {
    match text.trim().parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => fail(
            Some(node),
            format!("{what}: expected a finite number, got `{}`", text.trim()),
        ),
    }
}

fn text_number(node: Node) -> Result<f64, ImportError> {
    number(node, node.text().unwrap_or(""), "text")
}

fn text_vector(node: Node) -> Result<Vector3<f64>, ImportError> {
    let t = node.text().unwrap_or("");
    let v: Vec<&str> = t.split_whitespace().collect();
    if v.len() != 3 {
        return fail(
            Some(node),
            format!("expected three numbers `x y z`, got `{}`", t.trim()),
        );
    }
    Ok(Vector3::new(
        number(node, v[0], "x")?,
        number(node, v[1], "y")?,
        number(node, v[2], "z")?,
    ))
}

fn attr_number(node: Node, name: &str) -> Result<f64, ImportError> {
    match node.attribute(name) {
        Some(t) => number(node, t, &format!("attribute `{name}`")),
        None => fail(Some(node), format!("missing attribute `{name}`")),
    }
}

fn attr_number_or(node: Node, name: &str, default: f64) -> Result<f64, ImportError> {
    match node.attribute(name) {
        Some(t) => number(node, t, &format!("attribute `{name}`")),
        None => Ok(default),
    }
}

fn arr(v: &Vector3<f64>) -> Value {
    json!([v.x, v.y, v.z])
}

fn matrix(m: &Matrix3<f64>) -> Value {
    json!([
        [m[(0, 0)], m[(0, 1)], m[(0, 2)]],
        [m[(1, 0)], m[(1, 1)], m[(1, 2)]],
        [m[(2, 0)], m[(2, 1)], m[(2, 2)]]
    ])
}

/// One cable as imported, before the robot object is assembled.
struct ImportedCable {
    base: Vector3<f64>,
    attach: Vector3<f64>,
    pulley: Option<(Vector3<f64>, f64)>,
    force_min: Option<f64>,
    force_max: Option<f64>,
}

/// The platform as imported.
struct ImportedPlatform {
    rigid: bool,
    mass_kg: f64,
    inertia_com: Matrix3<f64>,
}

/// Assemble and check the robot object. A 3-DOF translational platform is
/// a cspr point mass: attachment offsets move into the base points
/// (`ρ = p + a − b = p − (b − a)`, exact without rotation).
fn assemble(
    platform: ImportedPlatform,
    cables: Vec<ImportedCable>,
    notes: &mut Vec<String>,
) -> Result<Value, ImportError> {
    let mut out = Vec::new();
    let mut shifted = false;
    for c in &cables {
        let mut cable = serde_json::Map::new();
        if platform.rigid {
            cable.insert("base".into(), arr(&c.base));
            cable.insert("attach".into(), arr(&c.attach));
        } else {
            shifted |= c.attach.norm() > 0.0;
            cable.insert("base".into(), arr(&(c.base - c.attach)));
        }
        if let Some((axis, radius)) = c.pulley {
            cable.insert(
                "pulley".into(),
                json!({"axis": arr(&axis), "radius_m": radius}),
            );
        }
        out.push(Value::Object(cable));
    }
    if shifted {
        notes.push(
            "3-DOF translational platform: imported as a point mass, each base point moved by \
             minus its attachment offset (exact for a platform that does not rotate)"
                .into(),
        );
    }
    let mut platform_obj = json!({
        "type": if platform.rigid { "rigid" } else { "point_mass" },
        "mass_kg": platform.mass_kg,
    });
    if platform.rigid {
        platform_obj["inertia_kgm2"] = matrix(&platform.inertia_com);
    }
    let mut robot = json!({"platform": platform_obj, "cables": out});
    let maxes: Vec<f64> = cables.iter().filter_map(|c| c.force_max).collect();
    if !maxes.is_empty() {
        let smallest = maxes.iter().cloned().fold(f64::INFINITY, f64::min);
        let largest = maxes.iter().cloned().fold(0.0, f64::max);
        robot["max_tension_n"] = json!(smallest);
        if largest > smallest || maxes.len() < cables.len() {
            notes.push(format!(
                "the cables' largest tensions differ ({smallest}–{largest} N); `max_tension_n` is the \
                 smallest, {smallest} N (give per-winch `max_tension_n` in `winches` for the others)"
            ));
        }
    }
    let mins: Vec<f64> = cables.iter().filter_map(|c| c.force_min).collect();
    let min = mins.iter().cloned().fold(0.0, f64::max);
    if min > 0.0 {
        notes.push(format!(
            "the model's smallest tension is {min} N: set `\"min_tension_n\": {min}` in the spec \
             (it belongs to the spec, not to the robot object)"
        ));
    }
    crate::spec::check_robot(&robot).map_err(|e| ImportError {
        element: String::new(),
        message: format!("the imported robot is not usable: {e}"),
    })?;
    Ok(robot)
}

// ------------------------------------------------------------------ CASPR

/// CASPR joint types cspr represents: 6-DOF spatial bodies and 3-DOF
/// translational ones (`T_XYZ`).
const CASPR_SPATIAL: [&str; 3] = ["SPATIAL", "SPATIAL_EULER_XYZ", "SPATIAL_QUATERNION"];

/// Import a CASPR model: `bodies` is the text of `X_bodies.xml`, `cables`
/// of `X_cables.xml`; `cable_set` picks a `<cable_set id>` (default: the
/// file's `default_cable_set`).
pub fn caspr(bodies: &str, cables: &str, cable_set: Option<&str>) -> Result<Imported, ImportError> {
    let mut notes = Vec::new();
    let bdoc = parse(bodies, "bodies file")?;
    let root = bdoc.root_element();
    if root.tag_name().name() != "bodies_system" {
        return fail(
            Some(root),
            "expected a CASPR bodies file with root <bodies_system>",
        );
    }
    let links = child(root, "links")?;
    let all: Vec<Node> = links.children().filter(|n| n.is_element()).collect();
    let link = match all.as_slice() {
        [one] => *one,
        [] => return fail(Some(links), "no link: cspr needs one rigid platform"),
        [_, second, ..] => {
            return fail(
                Some(*second),
                format!(
                    "{} links: cspr models one moving platform (multi-link, e.g. arms, cannot be represented)",
                    all.len()
                ),
            );
        }
    };
    if link.tag_name().name() != "link_rigid" {
        return fail(Some(link), "only <link_rigid> platforms can be represented");
    }
    let joint = child(link, "joint")?;
    let jtype = joint.attribute("type").unwrap_or("");
    let rigid = if CASPR_SPATIAL.contains(&jtype) {
        true
    } else if jtype == "T_XYZ" {
        false
    } else {
        return fail(
            Some(joint),
            format!(
                "joint type `{jtype}` cannot be represented: cspr plans 6-DOF spatial platforms \
                 ({}) and 3-DOF translational ones (T_XYZ)",
                CASPR_SPATIAL.join(", ")
            ),
        );
    };
    if let Some(q) = joint.attribute("q_initial") {
        notes.push(format!("CASPR's initial pose (q_initial) is `{q}`"));
    }
    let physical = child(link, "physical")?;
    let mass_node = child(physical, "mass")?;
    let mass = text_number(mass_node)?;
    if !(mass > 0.0) {
        return fail(Some(mass_node), "the mass must be positive");
    }
    let com = text_vector(child(physical, "com_location")?)?;
    let inertia_node = child(physical, "inertia")?;
    let mut inertia = Matrix3::zeros();
    for (name, (r, c)) in [
        ("Ixx", (0, 0)),
        ("Iyy", (1, 1)),
        ("Izz", (2, 2)),
        ("Ixy", (0, 1)),
        ("Ixz", (0, 2)),
        ("Iyz", (1, 2)),
    ] {
        let v = text_number(child(inertia_node, name)?)?;
        inertia[(r, c)] = v;
        inertia[(c, r)] = v;
    }
    match inertia_node.attribute("ref") {
        Some("com") => {}
        Some("joint") => {
            inertia -= (Matrix3::identity() * com.norm_squared() - com * com.transpose()) * mass;
            notes.push(format!(
                "inertia given about the joint frame: moved to the centre of mass {:?} m by the \
                 parallel-axis theorem",
                [com.x, com.y, com.z]
            ));
        }
        other => {
            return fail(
                Some(inertia_node),
                format!(
                    "attribute `ref` must be \"com\" or \"joint\", got {}",
                    other.map_or("nothing".to_string(), |o| format!("\"{o}\""))
                ),
            );
        }
    }
    let cdoc = parse(cables, "cables file")?;
    let croot = cdoc.root_element();
    if croot.tag_name().name() != "cables" {
        return fail(
            Some(croot),
            "expected a CASPR cables file with root <cables>",
        );
    }
    let wanted = cable_set.or(croot.attribute("default_cable_set"));
    let sets: Vec<Node> = children(croot, "cable_set").collect();
    let set = match wanted {
        Some(id) => sets.iter().find(|s| s.attribute("id") == Some(id)).copied(),
        None if sets.len() == 1 => sets.first().copied(),
        None => None,
    };
    let Some(set) = set else {
        let ids: Vec<&str> = sets.iter().filter_map(|s| s.attribute("id")).collect();
        return fail(
            Some(croot),
            format!(
                "no cable set {}; the file has {} (choose one with --cable-set)",
                wanted.map_or("chosen (no default_cable_set)".into(), |w| format!("`{w}`")),
                if ids.is_empty() {
                    "none".into()
                } else {
                    ids.join(", ")
                }
            ),
        );
    };
    let mut out = Vec::new();
    for cable in set.children().filter(|n| n.is_element()) {
        if cable.tag_name().name() != "cable_ideal" {
            return fail(
                Some(cable),
                format!(
                    "<{}> cannot be represented: cspr models ideal (inextensible) cables only",
                    cable.tag_name().name()
                ),
            );
        }
        out.push(caspr_cable(cable, com)?);
    }
    let robot = assemble(
        ImportedPlatform {
            rigid,
            mass_kg: mass,
            inertia_com: inertia,
        },
        out,
        &mut notes,
    )?;
    Ok(Imported { robot, notes })
}

fn caspr_cable(cable: Node, com: Vector3<f64>) -> Result<ImportedCable, ImportError> {
    let reference = match cable.attribute("attachment_reference") {
        Some("joint") => com,
        Some("com") => Vector3::zeros(),
        other => {
            return fail(
                Some(cable),
                format!(
                    "attribute `attachment_reference` must be \"joint\" or \"com\", got {}",
                    other.map_or("nothing".to_string(), |o| format!("\"{o}\""))
                ),
            );
        }
    };
    let (mut force_min, mut force_max) = (None, None);
    if let Ok(props) = child(cable, "properties") {
        if let Ok(n) = child(props, "force_min") {
            force_min = Some(text_number(n)?);
        }
        if let Ok(n) = child(props, "force_max") {
            let v = text_number(n)?;
            if !(v > 0.0) {
                return fail(Some(n), "the largest tension must be positive");
            }
            force_max = Some(v);
        }
    }
    let attachments = child(cable, "attachments")?;
    let points: Vec<Node> = attachments.children().filter(|n| n.is_element()).collect();
    if points.len() != 2 {
        return fail(
            Some(attachments),
            format!(
                "{} attachments: cspr cables run from one base point (or pulley) to one platform point",
                points.len()
            ),
        );
    }
    let (mut base, mut attach, mut pulley) = (None, None, None);
    for p in points {
        match p.tag_name().name() {
            "attachment" => {
                let link_node = child(p, "link")?;
                let link = text_number(link_node)?;
                let at = text_vector(child(p, "location")?)?;
                if link == 0.0 && base.is_none() {
                    base = Some(at);
                } else if link == 1.0 && attach.is_none() {
                    attach = Some(at - reference);
                } else {
                    return fail(
                        Some(link_node),
                        "each cable needs one attachment on link 0 (the base) and one on link 1 (the platform)",
                    );
                }
            }
            "base_rotating_pulley" if base.is_none() => {
                base = Some(text_vector(child(p, "fixed_location")?)?);
                let rnode = child(p, "pulley_radius")?;
                let radius = text_number(rnode)?;
                if !(radius > 0.0) {
                    return fail(Some(rnode), "the pulley radius must be positive");
                }
                let vnode = child(p, "cable_entry_vector")?;
                let axis = text_vector(vnode)?;
                if axis.norm() == 0.0 {
                    return fail(Some(vnode), "the cable entry vector must not be zero");
                }
                pulley = Some((axis.normalize(), radius));
            }
            other => {
                return fail(
                    Some(p),
                    format!(
                        "<{other}> cannot be represented here: a cable has one base point or \
                         base_rotating_pulley and one platform attachment"
                    ),
                );
            }
        }
    }
    let (Some(base), Some(attach)) = (base, attach) else {
        return fail(
            Some(attachments),
            "each cable needs one attachment on link 0 (the base) and one on link 1 (the platform)",
        );
    };
    Ok(ImportedCable {
        base,
        attach,
        pulley,
        force_min,
        force_max,
    })
}

// ------------------------------------------------------------------ WireX

/// Import a WireX robot file (`.wcrfx`): `<models><robot>` with one
/// `<chain>` per cable in `<geometry>` and one `<platform>`.
pub fn wirex(text: &str) -> Result<Imported, ImportError> {
    let mut notes = Vec::new();
    let doc = parse(text, "WireX robot file")?;
    let root = doc.root_element();
    if root.tag_name().name() != "models" {
        return fail(Some(root), "expected a WireX robot file with root <models>");
    }
    let robots: Vec<Node> = children(root, "robot").collect();
    let robot = match robots.as_slice() {
        [one] => *one,
        [] => return fail(Some(root), "no <robot>"),
        [_, second, ..] => {
            return fail(Some(*second), "several robots in one file; keep one");
        }
    };
    let rigid = match robot.attribute("motionpattern").unwrap_or("3R3T") {
        "3R3T" => true,
        "3T" => false,
        other => {
            return fail(
                Some(robot),
                format!(
                    "motion pattern `{other}` cannot be represented: cspr plans 3R3T (6-DOF) and 3T \
                     (3-DOF translational) robots"
                ),
            );
        }
    };
    let platforms: Vec<Node> = children(robot, "platform").collect();
    let platform = match platforms.as_slice() {
        [one] => *one,
        [] => return fail(Some(robot), "missing <platform> (mass and inertia)"),
        [_, second, ..] => {
            return fail(
                Some(*second),
                "several platforms: cspr models one moving platform",
            );
        }
    };
    let mass = attr_number(platform, "mass")?;
    if !(mass > 0.0) {
        return fail(Some(platform), "the platform's `mass` must be positive");
    }
    let cog = match child(platform, "centerofgravity") {
        Ok(n) => Vector3::new(
            attr_number_or(n, "x", 0.0)?,
            attr_number_or(n, "y", 0.0)?,
            attr_number_or(n, "z", 0.0)?,
        ),
        Err(_) => Vector3::zeros(),
    };
    let mut inertia = Matrix3::zeros();
    if rigid {
        let n = child(platform, "inertiatensor")?;
        for (r, a) in ["x", "y", "z"].iter().enumerate() {
            for (c, b) in ["x", "y", "z"].iter().enumerate() {
                let name = format!("I{a}{b}");
                // Off-diagonal entries may be given once (Ixy) or twice.
                let v = match n.attribute(name.as_str()) {
                    Some(_) => attr_number(n, &name)?,
                    None => match n.attribute(format!("I{b}{a}").as_str()) {
                        Some(_) => attr_number(n, &format!("I{b}{a}"))?,
                        None if r != c => 0.0,
                        None => return fail(Some(n), format!("missing attribute `{name}`")),
                    },
                };
                inertia[(r, c)] = v;
            }
        }
    }
    let geometry = child(robot, "geometry")?;
    let mut cables = Vec::new();
    let mut pulleys = 0;
    for chain in geometry.children().filter(|n| n.is_element()) {
        if chain.tag_name().name() != "chain" {
            return fail(Some(chain), "expected <chain> elements in <geometry>");
        }
        let base = child(chain, "base")?;
        let plat = child(chain, "platform")?;
        let point = |n: Node| -> Result<Vector3<f64>, ImportError> {
            Ok(Vector3::new(
                attr_number(n, "x")?,
                attr_number(n, "y")?,
                attr_number(n, "z")?,
            ))
        };
        let radius = attr_number_or(base, "radius", 0.0)?;
        let pulley = if radius > 0.0 {
            pulleys += 1;
            let axis = Vector3::new(
                attr_number_or(base, "a13", 0.0)?,
                attr_number_or(base, "a23", 0.0)?,
                attr_number_or(base, "a33", 1.0)?,
            );
            if axis.norm() == 0.0 {
                return fail(
                    Some(base),
                    "the base frame's z axis (a13, a23, a33) must not be zero",
                );
            }
            Some((axis.normalize(), radius))
        } else if radius < 0.0 {
            return fail(Some(base), "the pulley `radius` must not be negative");
        } else {
            None
        };
        cables.push(ImportedCable {
            base: point(base)?,
            attach: point(plat)? - cog,
            pulley,
            force_min: None,
            force_max: None,
        });
    }
    if pulleys > 0 {
        notes.push(format!(
            "{pulleys} cable(s) over pulleys (the bases' `radius`; swivel axis = the base frame's z axis)"
        ));
    }
    notes.push(
        "WireX robot files carry no cable tension limits: add `max_tension_n` to the robot and \
         `min_tension_n` to the spec"
            .into(),
    );
    let robot = assemble(
        ImportedPlatform {
            rigid,
            mass_kg: mass,
            inertia_com: inertia,
        },
        cables,
        &mut notes,
    )?;
    Ok(Imported { robot, notes })
}
