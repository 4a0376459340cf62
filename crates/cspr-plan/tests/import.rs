//! Model import (`cspr_plan::import`), on cspr's own fixtures in CASPR's and
//! WireX's formats (tests/fixtures):
//! - `caspr`: the CoGiRo-sized model with its pulley set, the frame offsets
//!   (centre of mass 0.5 m above the joint frame: attachments and inertia
//!   moved), the cable-set choice, a 3-DOF translational platform;
//! - `wirex`: the 8-cable frame with pulleys on four bases;
//! - `refused`: bad XML and models cspr cannot represent, each naming the element.

use cspr_plan::import::{self, ImportError};
use serde_json::Value;
use std::path::PathBuf;

fn fixture(name: &str) -> String {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(name);
    std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn v3(v: &Value) -> [f64; 3] {
    [0, 1, 2].map(|i| v[i].as_f64().unwrap())
}

fn close(a: [f64; 3], b: [f64; 3]) -> bool {
    (0..3).all(|i| (a[i] - b[i]).abs() < 1e-12)
}

mod caspr {
    use super::*;

    fn cogiro(set: Option<&str>) -> import::Imported {
        import::caspr(
            &fixture("cogiro_bodies.xml"),
            &fixture("cogiro_cables.xml"),
            set,
        )
        .unwrap()
    }

    #[test]
    fn pulleys_frames_and_limits() {
        let imp = cogiro(None);
        let r = &imp.robot;
        assert_eq!(r["platform"]["type"], "rigid");
        assert_eq!(r["platform"]["mass_kg"], 120.0);
        // Inertia given about the joint frame, centre of mass c = (0, 0, 0.5):
        // I_com = I_joint − m(|c|² 1 − c cᵀ) → I_xx = I_yy = 50 − 120·0.25 = 20.
        let i = &r["platform"]["inertia_kgm2"];
        assert!((i[0][0].as_f64().unwrap() - 20.0).abs() < 1e-12);
        assert!((i[1][1].as_f64().unwrap() - 20.0).abs() < 1e-12);
        assert!((i[2][2].as_f64().unwrap() - 20.0).abs() < 1e-12);
        let cables = r["cables"].as_array().unwrap();
        assert_eq!(cables.len(), 8);
        // Cable 2: location (−0.51, 0.35, 1.0) in the joint frame → 0.5 m lower
        // from the centre of mass.
        assert!(close(v3(&cables[1]["attach"]), [-0.51, 0.35, 0.5]));
        assert!(close(v3(&cables[0]["attach"]), [0.50, -0.49, -0.5]));
        assert!(close(v3(&cables[0]["base"]), [-7.18, -5.44, 5.39]));
        assert_eq!(cables[0]["pulley"]["radius_m"], 0.1);
        assert!(close(v3(&cables[0]["pulley"]["axis"]), [0.0, 0.0, 1.0]));
        assert_eq!(r["max_tension_n"], 5000.0);
        let notes = imp.notes.join("\n");
        assert!(notes.contains("\"min_tension_n\": 100"), "{notes}");
        assert!(notes.contains("parallel-axis"), "{notes}");
        // The result is a valid spec robot.
        cspr_plan::spec::check_robot(r).unwrap();
    }

    #[test]
    fn cable_set_is_chosen() {
        let imp = cogiro(Some("points"));
        let cables = imp.robot["cables"].as_array().unwrap();
        assert!(cables.iter().all(|c| c.get("pulley").is_none()));
        let e = import::caspr(
            &fixture("cogiro_bodies.xml"),
            &fixture("cogiro_cables.xml"),
            Some("nope"),
        )
        .unwrap_err();
        assert!(
            e.message.contains("points, pulleys") && e.message.contains("--cable-set"),
            "{e}"
        );
    }

    #[test]
    fn com_referenced_attachments_and_translational_platforms() {
        let bodies = fixture("cogiro_bodies.xml")
            .replace("SPATIAL_EULER_XYZ", "T_XYZ")
            .replace("q_initial=\"0 0 2 0 0 0\"", "q_initial=\"0 0 2\"");
        let cables = fixture("cogiro_cables.xml").replace(
            "attachment_reference=\"joint\"",
            "attachment_reference=\"com\"",
        );
        let imp = import::caspr(&bodies, &cables, Some("points")).unwrap();
        let r = &imp.robot;
        assert_eq!(r["platform"]["type"], "point_mass");
        let c = &r["cables"][1];
        // Attachment (−0.51, 0.35, 1.0) from the centre of mass: the base
        // point moves by minus it.
        assert!(close(
            v3(&c["base"]),
            [-7.46 + 0.51, -5.15 - 0.35, 5.40 - 1.0]
        ));
        assert!(c.get("attach").is_none());
        assert!(imp.notes.join(" ").contains("point mass"));
    }
}

mod wirex {
    use super::*;

    #[test]
    fn frame_with_pulleys() {
        let imp = import::wirex(&fixture("frame8.wcrfx")).unwrap();
        let r = &imp.robot;
        assert_eq!(r["platform"]["type"], "rigid");
        assert_eq!(r["platform"]["mass_kg"], 10.0);
        assert_eq!(r["platform"]["inertia_kgm2"][1][1], 0.6);
        let cables = r["cables"].as_array().unwrap();
        assert_eq!(cables.len(), 8);
        // Attachments from the centre of gravity (0, 0, 0.2).
        assert!(close(v3(&cables[0]["attach"]), [-0.2, 0.15, 0.1]));
        assert!(close(v3(&cables[4]["attach"]), [-0.2, 0.15, -0.1]));
        // The upper bases' frames turn z down: the swivel axis is −z.
        assert!(close(v3(&cables[0]["pulley"]["axis"]), [0.0, 0.0, -1.0]));
        assert_eq!(cables[0]["pulley"]["radius_m"], 0.05);
        assert!(cables[4].get("pulley").is_none());
        assert!(r.get("max_tension_n").is_none());
        assert!(imp.notes.join(" ").contains("no cable tension limits"));
    }
}

mod refused {
    use super::*;

    fn bodies() -> String {
        fixture("cogiro_bodies.xml")
    }
    fn cables() -> String {
        fixture("cogiro_cables.xml")
    }

    fn caspr_err(bodies: &str, cables: &str) -> ImportError {
        import::caspr(bodies, cables, None).unwrap_err()
    }

    #[test]
    fn bad_xml() {
        let e = caspr_err("<bodies_system><links>", &cables());
        assert!(
            e.message.contains("not well-formed XML (bodies file)"),
            "{e}"
        );
        let e = import::wirex("<models><robot></models>").unwrap_err();
        assert!(e.message.contains("not well-formed XML"), "{e}");
        let e = caspr_err(
            &bodies().replace("<mass>120</mass>", "<mass>heavy</mass>"),
            &cables(),
        );
        assert!(e.element.ends_with("physical/mass"), "{e}");
        assert!(e.message.contains("`heavy`"), "{e}");
        let e = caspr_err(
            &bodies().replace("<com_location>0 0 0.5", "<com_location>0 0.5"),
            &cables(),
        );
        assert!(e.element.ends_with("com_location"), "{e}");
    }

    #[test]
    fn several_links() {
        let b = bodies();
        let link = &b[b.find("<link_rigid").unwrap()..b.find("</links>").unwrap()];
        let two = b.replace(
            "</links>",
            &format!("{}</links>", link.replace("num=\"1\"", "num=\"2\"")),
        );
        let e = caspr_err(&two, &cables());
        assert_eq!(e.element, "bodies_system/links/link_rigid[2]", "{e}");
        assert!(e.message.contains("2 links"), "{e}");
    }

    #[test]
    fn joints_other_than_spatial_or_translational() {
        let e = caspr_err(
            &bodies().replace("SPATIAL_EULER_XYZ", "PLANAR_XY"),
            &cables(),
        );
        assert_eq!(e.element, "bodies_system/links/link_rigid[1]/joint", "{e}");
        assert!(e.message.contains("`PLANAR_XY`"), "{e}");
        let w = fixture("frame8.wcrfx").replace("motionpattern=\"3R3T\"", "motionpattern=\"1R2T\"");
        let e = import::wirex(&w).unwrap_err();
        assert!(
            e.element.starts_with("models/robot") && e.message.contains("`1R2T`"),
            "{e}"
        );
    }

    #[test]
    fn spring_cables_and_multi_point_cables() {
        let c = r#"<cables default_cable_set="s"><cable_set id="s">
            <cable_linear_spring name="3" attachment_reference="joint"/></cable_set></cables>"#;
        let e = caspr_err(&bodies(), c);
        assert_eq!(
            e.element, "cables/cable_set[s]/cable_linear_spring[3]",
            "{e}"
        );
        assert!(e.message.contains("ideal"), "{e}");
        let extra =
            "<attachment><link>1</link><location>0 0 0</location></attachment></attachments>";
        let c = cables().replacen("</attachments>", extra, 1);
        let e = import::caspr(&bodies(), &c, Some("points")).unwrap_err();
        assert_eq!(
            e.element, "cables/cable_set[points]/cable_ideal[cable 1]/attachments",
            "{e}"
        );
        assert!(e.message.contains("3 attachments"), "{e}");
        let e = import::caspr(
            &bodies(),
            &cables().replacen("attachment_reference=\"joint\"", "", 1),
            Some("points"),
        )
        .unwrap_err();
        assert!(e.message.contains("attachment_reference"), "{e}");
    }
}
