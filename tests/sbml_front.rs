//! The SBML front end against the SBML Test Suite (tests/sbml/cases): every case is read,
//! flattened and integrated here by a reference evaluator and an adaptive Dormand-Prince
//! method, and every listed variable at every output time is compared with the suite's
//! results. This checks the flattening's SBML semantics independently of the engine.

#[path = "sbml/support.rs"]
mod support;

use polymorph::sbml::{self, SbmlError};
use std::path::{Path, PathBuf};
use support::{Model, Tolerance, integrate, read_results, read_settings};

#[derive(Debug)]
enum Outcome {
    Pass,
    Refused(String),
    Fail(String),
}

fn cases_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/sbml/cases")
}

fn model_file(dir: &Path, case: &str) -> PathBuf {
    let l3v2 = dir.join(format!("{case}-sbml-l3v2.xml"));
    if l3v2.exists() {
        l3v2
    } else {
        dir.join(format!("{case}-sbml-l3v1.xml"))
    }
}

fn run_case(dir: &Path, case: &str) -> Outcome {
    let system = match sbml::read_file(&model_file(dir, case)) {
        Ok(s) => s,
        Err(e @ SbmlError::Unsupported { .. }) => return Outcome::Refused(e.to_string()),
        Err(e) => return Outcome::Fail(format!("read: {e}")),
    };
    let settings = match read_settings(&dir.join(format!("{case}-settings.txt"))) {
        Ok(s) => s,
        Err(e) => return Outcome::Fail(e),
    };
    let (header, rows) = match read_results(&dir.join(format!("{case}-results.csv"))) {
        Ok(r) => r,
        Err(e) => return Outcome::Fail(e),
    };
    let mut outputs = Vec::new();
    for v in &settings.variables {
        let species = matches!(
            system.symbols.get(v).map(|s| s.kind),
            Some(sbml::Kind::Species { .. })
        );
        let e = if species && settings.amount.contains(v) {
            system.amount(v)
        } else if species && settings.concentration.contains(v) {
            system.concentration(v)
        } else {
            system.value(v)
        };
        let Some(e) = e else {
            return Outcome::Fail(format!("no variable '{v}' in the system"));
        };
        // Column 0 is the time, whatever its name (case 01820 has a parameter 'Time').
        let Some(column) = header.iter().skip(1).position(|h| h == v).map(|c| c + 1) else {
            return Outcome::Fail(format!("no column '{v}' in the results"));
        };
        outputs.push((v.clone(), e, column));
    }
    let times: Vec<f64> = (0..=settings.steps)
        .map(|i| settings.start + settings.duration * i as f64 / settings.steps as f64)
        .collect();
    let mut model = Model::new(&system);
    let y0 = model.initial();
    let tol = Tolerance {
        relative: 1e-10,
        absolute: 1e-16,
        max_steps: 2_000_000,
    };
    let mut simulated: Vec<Vec<f64>> = Vec::new();
    let result = integrate(&mut model, 0.0, y0, &times, &tol, |m, t, y| {
        m.assign(t, y);
        simulated.push(outputs.iter().map(|(_, e, _)| m.value(e, t, y)).collect());
    });
    if let Err(e) = result {
        return Outcome::Fail(format!("integration: {e}"));
    }
    if rows.len() != times.len() {
        return Outcome::Fail(format!(
            "{} rows of results for {} times",
            rows.len(),
            times.len()
        ));
    }
    for (row, (sim, t)) in rows.iter().zip(simulated.iter().zip(&times)) {
        for ((name, _, column), &got) in outputs.iter().zip(sim) {
            let want = row[*column];
            let ok = if want.is_nan() {
                got.is_nan()
            } else if want.is_infinite() {
                got == want
            } else {
                (got - want).abs() <= settings.absolute + settings.relative * want.abs()
            };
            if !ok {
                return Outcome::Fail(format!("{name} at t = {t}: {got:e}, expected {want:e}"));
            }
        }
    }
    Outcome::Pass
}

#[test]
fn sbml_test_suite() {
    let dir = cases_dir();
    let mut cases: Vec<String> = std::fs::read_dir(&dir)
        .expect("tests/sbml/cases")
        .filter_map(|e| e.ok())
        .filter(|e| e.path().is_dir())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    cases.sort();
    assert_eq!(cases.len(), 680, "the suite's 680 cases");
    let mut passed = 0;
    let mut problems = Vec::new();
    let mut refused = Vec::new();
    for case in &cases {
        let case_dir = dir.join(case);
        let outcome = std::panic::catch_unwind(|| run_case(&case_dir, case))
            .unwrap_or_else(|_| Outcome::Fail("panicked".into()));
        match outcome {
            Outcome::Pass => passed += 1,
            Outcome::Refused(why) => refused.push((case.clone(), why)),
            Outcome::Fail(why) => problems.push(format!("{case}: {why}")),
        }
    }
    println!(
        "{passed} passed, {} refused, {} failed",
        refused.len(),
        problems.len()
    );
    for (case, why) in &refused {
        println!("refused {case}: {why}");
    }
    for p in &problems {
        println!("FAILED {p}");
    }
    assert!(
        problems.is_empty(),
        "{} cases failed:\n{}",
        problems.len(),
        problems.join("\n")
    );
    // The suite's selection holds only supported features, so none may be refused.
    assert!(refused.is_empty(), "{} cases refused", refused.len());
    assert_eq!(passed, cases.len());
}

// Refusals and malformed input: each a typed error at the right line.

/// An L3V2 document with `body` inside its model (one compartment C, species S, parameter k).
fn document(body: &str) -> String {
    format!(
        r#"<?xml version="1.0" encoding="UTF-8"?>
<sbml xmlns="http://www.sbml.org/sbml/level3/version2/core" level="3" version="2">
  <model id="m">
    <listOfCompartments>
      <compartment id="C" size="1" constant="true"/>
    </listOfCompartments>
    <listOfSpecies>
      <species id="S" compartment="C" initialAmount="1" hasOnlySubstanceUnits="false" boundaryCondition="false" constant="false"/>
    </listOfSpecies>
    <listOfParameters>
      <parameter id="k" value="2" constant="true"/>
    </listOfParameters>
{body}
  </model>
</sbml>
"#
    )
}

/// A reaction `S ->` with the given kinetic law math.
fn decay(math: &str) -> String {
    document(&format!(
        r#"    <listOfReactions>
      <reaction id="R" reversible="false">
        <listOfReactants>
          <speciesReference species="S" stoichiometry="1" constant="true"/>
        </listOfReactants>
        <kineticLaw>
          <math xmlns="http://www.w3.org/1998/Math/MathML">
{math}
          </math>
        </kineticLaw>
      </reaction>
    </listOfReactions>"#
    ))
}

/// The 1-based line of the first occurrence of `marker`.
fn line_of(text: &str, marker: &str) -> u32 {
    let at = text.find(marker).unwrap_or_else(|| panic!("no {marker}"));
    text[..at].matches('\n').count() as u32 + 1
}

fn error_of(text: &str) -> SbmlError {
    match sbml::read_str(text) {
        Ok(_) => panic!("read without error:\n{text}"),
        Err(e) => e,
    }
}

#[test]
fn an_event_is_refused_at_its_line() {
    let text = document(
        r#"    <listOfEvents>
      <event id="pulse" useValuesFromTriggerTime="true">
        <trigger initialValue="true" persistent="true">
          <math xmlns="http://www.w3.org/1998/Math/MathML"><true/></math>
        </trigger>
      </event>
    </listOfEvents>"#,
    );
    let e = error_of(&text);
    let SbmlError::Unsupported {
        element,
        feature,
        at,
    } = &e
    else {
        panic!("{e}");
    };
    assert_eq!(element.tag, "event");
    assert_eq!(element.id.as_deref(), Some("pulse"));
    assert!(feature.contains("event"), "{feature}");
    assert_eq!(at.line, line_of(&text, "<event "));
    assert!(e.to_string().starts_with(&format!("{}:", at.line)), "{e}");
}

#[test]
fn a_delay_is_refused_at_its_csymbol() {
    let text = decay(
        r#"            <apply><times/><ci> k </ci>
              <apply>
                <csymbol encoding="text" definitionURL="http://www.sbml.org/sbml/symbols/delay"> delay </csymbol>
                <ci> S </ci><cn> 1 </cn>
              </apply>
            </apply>"#,
    );
    let e = error_of(&text);
    let SbmlError::Unsupported {
        element,
        feature,
        at,
    } = &e
    else {
        panic!("{e}");
    };
    assert_eq!(
        (element.tag.as_str(), element.id.as_deref()),
        ("reaction", Some("R"))
    );
    assert!(feature.contains("delay"), "{feature}");
    assert_eq!(at.line, line_of(&text, "<csymbol"));
}

#[test]
fn malformed_mathml_is_located() {
    let text = decay("            <apply><frobnicate/><ci> S </ci></apply>");
    let e = error_of(&text);
    let SbmlError::MathMl { message, at, .. } = &e else {
        panic!("{e}");
    };
    assert!(message.contains("frobnicate"), "{message}");
    assert_eq!(at.line, line_of(&text, "<frobnicate"));

    let text = decay("            <apply>\n<divide/><ci> S </ci><ci> k </ci><cn> 3 </cn></apply>");
    let e = error_of(&text);
    let SbmlError::MathMl { message, at, .. } = &e else {
        panic!("{e}");
    };
    assert!(message.contains("takes 2 argument(s), not 3"), "{message}");
    assert_eq!(at.line, line_of(&text, "<divide"));

    let text = decay("            <cn type=\"integer\"> 1.5 </cn>");
    let e = error_of(&text);
    let SbmlError::MathMl { at, .. } = &e else {
        panic!("{e}");
    };
    assert_eq!(at.line, line_of(&text, "<cn"));
}

#[test]
fn text_that_is_not_xml_or_not_sbml_says_so() {
    let text = "time,S\n0,1\n<unclosed";
    let e = error_of(text);
    let SbmlError::Xml { at, .. } = &e else {
        panic!("{e}");
    };
    assert_eq!(at.line, 1, "{e}");

    let text = document("").replace("</model>", "</modle>");
    let e = error_of(&text);
    let SbmlError::Xml { at, .. } = &e else {
        panic!("{e}");
    };
    assert_eq!(at.line, line_of(&text, "</modle>"), "{e}");

    let text = "<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\"/>\n";
    let e = error_of(text);
    let SbmlError::NotSbml { message, at } = &e else {
        panic!("{e}");
    };
    assert!(message.contains("VTKFile"), "{message}");
    assert_eq!(at.line, 2);

    let text = "<sbml xmlns=\"http://www.sbml.org/sbml/level3/version2/core\" level=\"3\" version=\"2\">\n  <model>\n";
    let e = error_of(text);
    assert!(matches!(e, SbmlError::Xml { .. }), "{e}");
}

/// Each refused feature names itself, at the element that uses it.
#[test]
fn unsupported_features_are_refused_where_they_stand() {
    let algebraic = document(
        r#"    <listOfRules>
      <algebraicRule>
        <math xmlns="http://www.w3.org/1998/Math/MathML"><ci> S </ci></math>
      </algebraicRule>
    </listOfRules>"#,
    );
    let fast =
        decay("<ci> k </ci>").replace("reversible=\"false\"", "reversible=\"false\" fast=\"true\"");
    let rate_of = decay(
        "<apply><csymbol encoding=\"text\" definitionURL=\"http://www.sbml.org/sbml/symbols/rateOf\"> rateOf </csymbol><ci> S </ci></apply>",
    );
    let stoichiometry_math = decay("<ci> k </ci>").replace(
        r#"<speciesReference species="S" stoichiometry="1" constant="true"/>"#,
        r#"<speciesReference species="S" constant="true"><stoichiometryMath/></speciesReference>"#,
    );
    let comp = document("").replace(
        "level=\"3\" version=\"2\"",
        "xmlns:comp=\"http://www.sbml.org/sbml/level3/version1/comp/version1\" comp:required=\"true\" level=\"3\" version=\"2\"",
    );
    let conversion = document("").replace(
        "<model id=\"m\">",
        "<model id=\"m\" conversionFactor=\"k\">",
    );
    let cases = [
        (algebraic, "algebraic rule", "<algebraicRule"),
        (fast, "fast reaction", "<reaction"),
        (rate_of, "rateOf", "<csymbol"),
        (
            stoichiometry_math,
            "stoichiometryMath",
            "<stoichiometryMath",
        ),
        (comp, "package 'comp'", "<sbml"),
        (conversion, "conversion factor", "<model"),
    ];
    for (text, feature, marker) in cases {
        let e = error_of(&text);
        let SbmlError::Unsupported {
            feature: named, at, ..
        } = &e
        else {
            panic!("{feature}: {e}");
        };
        assert!(named.contains(feature), "{feature}: {e}");
        assert_eq!(at.line, line_of(&text, marker), "{feature}: {e}");
    }
}

#[test]
fn invalid_models_are_located() {
    let cycle = document(
        r#"    <listOfRules>
      <assignmentRule variable="a">
        <math xmlns="http://www.w3.org/1998/Math/MathML"><ci> b </ci></math>
      </assignmentRule>
      <assignmentRule variable="b">
        <math xmlns="http://www.w3.org/1998/Math/MathML"><apply><plus/><ci> a </ci><ci> k </ci></apply></math>
      </assignmentRule>
    </listOfRules>"#,
    )
    .replace(
        "<parameter id=\"k\" value=\"2\" constant=\"true\"/>",
        "<parameter id=\"k\" value=\"2\" constant=\"true\"/>\n      <parameter id=\"a\" constant=\"false\"/>\n      <parameter id=\"b\" constant=\"false\"/>",
    );
    let e = error_of(&cycle);
    let SbmlError::Invalid { message, at, .. } = &e else {
        panic!("{e}");
    };
    assert!(message.contains("depend on each other"), "{message}");
    let rules = [
        line_of(&cycle, "<assignmentRule variable=\"a\""),
        line_of(&cycle, "<assignmentRule variable=\"b\""),
    ];
    assert!(rules.contains(&at.line), "{e}");

    let undefined = decay("            <apply><times/><ci> k </ci><ci> nowhere </ci></apply>");
    let e = error_of(&undefined);
    let SbmlError::Invalid { message, at, .. } = &e else {
        panic!("{e}");
    };
    assert!(message.contains("'nowhere' is not defined"), "{message}");
    assert_eq!(at.line, line_of(&undefined, "<ci> nowhere"));
}

/// Level 2 Version 4: its defaults (stoichiometry 1, the constant flags) and kinetic-law
/// parameters that shadow globals.
#[test]
fn level_2_version_4_reads_with_its_defaults() {
    let text = r#"<?xml version="1.0" encoding="UTF-8"?>
<sbml xmlns="http://www.sbml.org/sbml/level2/version4" level="2" version="4">
  <model id="l2">
    <listOfCompartments>
      <compartment id="C" size="2"/>
    </listOfCompartments>
    <listOfSpecies>
      <species id="S" compartment="C" initialConcentration="3"/>
      <species id="P" compartment="C" initialAmount="0"/>
    </listOfSpecies>
    <listOfParameters>
      <parameter id="k" value="100"/>
    </listOfParameters>
    <listOfReactions>
      <reaction id="R">
        <listOfReactants><speciesReference species="S"/></listOfReactants>
        <listOfProducts><speciesReference species="P" stoichiometry="2"/></listOfProducts>
        <kineticLaw>
          <math xmlns="http://www.w3.org/1998/Math/MathML">
            <apply><times/><ci> C </ci><ci> k </ci><ci> S </ci></apply>
          </math>
          <listOfParameters><parameter id="k" value="0.5"/></listOfParameters>
        </kineticLaw>
      </reaction>
    </listOfReactions>
  </model>
</sbml>
"#;
    let system = sbml::read_str(text).expect("reads");
    assert_eq!((system.level, system.version), (2, 4));
    assert_eq!(system.states.len(), 2);
    let mut model = Model::new(&system);
    let y = model.initial();
    assert_eq!(y, vec![6.0, 0.0], "amounts: 3 mol/l x 2 l, and 0");
    let mut dy = vec![0.0; 2];
    model.rates(0.0, &y, &mut dy);
    // The local k = 0.5 shadows the global 100: v = C k [S] = 2 x 0.5 x 3.
    assert_eq!(dy, vec![-3.0, 6.0]);
}
