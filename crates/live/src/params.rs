//! The stream's parameters: what QTM answers to `GetParameters General 3D Force` (XML), as far
//! as legspring needs them: the camera frame rate, the marker labels, and each plate's rate and
//! place in the lab.

use ingest::Vec3;

/// One force plate as the parameters describe it.
#[derive(Debug, Clone, PartialEq)]
pub struct PlateParams {
    /// Its id in the data frames.
    pub id: i32,
    /// Its name.
    pub name: String,
    /// Its type or model.
    pub kind: String,
    /// Sample rate, Hz.
    pub rate_hz: f64,
    /// Corners in the lab (m), in the order +x+y, −x+y, −x−y, +x−y of the plate frame.
    pub corners_m: [Vec3; 4],
    /// Sensor origin in plate coordinates (m); `<Origin>` in the XML, zero when absent.
    pub origin_m: Vec3,
}

/// The parameters of a stream.
#[derive(Debug, Clone, PartialEq)]
pub struct Parameters {
    /// Camera frame rate, Hz.
    pub frame_rate_hz: f64,
    /// Marker labels, in the order of the 3D component.
    pub labels: Vec<String>,
    /// Force plates.
    pub plates: Vec<PlateParams>,
}

/// What is wrong with a parameters XML.
#[derive(Debug, thiserror::Error)]
#[error("parameters XML: {0}")]
pub struct ParamsError(String);

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn xyz(tag: &str, v: Vec3, scale: f64) -> String {
    format!(
        "<{tag}><X>{}</X><Y>{}</Y><Z>{}</Z></{tag}>",
        v[0] * scale,
        v[1] * scale,
        v[2] * scale
    )
}

impl Parameters {
    /// The XML QTM would send (lengths in mm).
    pub fn to_xml(&self) -> String {
        let mut x = format!(
            "<QTM_Parameters_Ver_{}><General><Frequency>{}</Frequency></General><The_3D>",
            crate::protocol::VERSION,
            self.frame_rate_hz
        );
        for l in &self.labels {
            x += &format!("<Label><Name>{}</Name></Label>", escape(l));
        }
        x += "</The_3D><Force><Unit_Length>mm</Unit_Length><Unit_Force>N</Unit_Force>";
        for p in &self.plates {
            x += &format!(
                "<Plate><Plate_ID>{}</Plate_ID><Name>{}</Name><Type>{}</Type><Frequency>{}</Frequency><Location>",
                p.id,
                escape(&p.name),
                escape(&p.kind),
                p.rate_hz
            );
            for (k, c) in p.corners_m.iter().enumerate() {
                x += &xyz(&format!("Corner{}", k + 1), *c, 1000.0);
            }
            x += "</Location>";
            x += &xyz("Origin", p.origin_m, 1000.0);
            x += "</Plate>";
        }
        x += &format!("</Force></QTM_Parameters_Ver_{}>", crate::protocol::VERSION);
        x
    }

    /// Reads the parameters from QTM's XML (lengths in mm).
    pub fn from_xml(text: &str) -> Result<Parameters, ParamsError> {
        fn child<'a, 'i>(n: roxmltree::Node<'a, 'i>, tag: &str) -> Option<roxmltree::Node<'a, 'i>> {
            n.children().find(|c| c.has_tag_name(tag))
        }
        let doc = roxmltree::Document::parse(text).map_err(|e| ParamsError(e.to_string()))?;
        let root = doc.root_element();
        let number = |n: roxmltree::Node<'_, '_>, tag: &str| -> Result<f64, ParamsError> {
            let t = child(n, tag)
                .and_then(|c| c.text())
                .ok_or_else(|| ParamsError(format!("<{}> lacks <{tag}>", n.tag_name().name())))?;
            t.trim()
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| ParamsError(format!("<{tag}>: expected a number, found {t:?}")))
        };
        let point = |n: roxmltree::Node<'_, '_>| -> Result<Vec3, ParamsError> {
            Ok([
                number(n, "X")? / 1000.0,
                number(n, "Y")? / 1000.0,
                number(n, "Z")? / 1000.0,
            ])
        };
        let general = child(root, "General").ok_or_else(|| ParamsError("no <General>".into()))?;
        let frame_rate_hz = number(general, "Frequency")?;
        if frame_rate_hz <= 0.0 {
            return Err(ParamsError(format!(
                "<General><Frequency>: expected a rate above 0 Hz, found {frame_rate_hz}"
            )));
        }
        let labels = child(root, "The_3D")
            .map(|t| {
                t.children()
                    .filter(|c| c.has_tag_name("Label"))
                    .map(|l| {
                        child(l, "Name")
                            .and_then(|n| n.text())
                            .unwrap_or("")
                            .to_string()
                    })
                    .collect()
            })
            .unwrap_or_default();
        let mut plates = Vec::new();
        if let Some(force) = child(root, "Force") {
            for p in force.children().filter(|c| c.has_tag_name("Plate")) {
                let id = number(p, "Plate_ID").or_else(|_| number(p, "Force_Plate_Index"))? as i32;
                let text = |tag: &str| {
                    child(p, tag)
                        .and_then(|c| c.text())
                        .unwrap_or("")
                        .to_string()
                };
                let location = child(p, "Location")
                    .ok_or_else(|| ParamsError(format!("plate {id} has no <Location>")))?;
                let mut corners_m = [[0.0; 3]; 4];
                for (k, c) in corners_m.iter_mut().enumerate() {
                    let tag = format!("Corner{}", k + 1);
                    *c = point(child(location, &tag).ok_or_else(|| {
                        ParamsError(format!("plate {id}'s <Location> lacks <{tag}>"))
                    })?)?;
                }
                let rate_hz = number(p, "Frequency")?;
                if rate_hz <= 0.0 {
                    return Err(ParamsError(format!(
                        "plate {id} <Frequency>: expected a rate above 0 Hz, found {rate_hz}"
                    )));
                }
                plates.push(PlateParams {
                    id,
                    name: text("Name"),
                    kind: text("Type"),
                    rate_hz,
                    corners_m,
                    origin_m: child(p, "Origin")
                        .map(point)
                        .transpose()?
                        .unwrap_or([0.0; 3]),
                });
            }
        }
        Ok(Parameters {
            frame_rate_hz,
            labels,
            plates,
        })
    }
}

/// Two markers at 200 Hz and one plate at 1 kHz (the tests' stream).
#[cfg(test)]
pub(crate) fn example() -> Parameters {
    Parameters {
        frame_rate_hz: 200.0,
        labels: vec!["A".into(), "B".into()],
        plates: vec![PlateParams {
            id: 1,
            name: "plate".into(),
            kind: "Kistler".into(),
            rate_hz: 1000.0,
            corners_m: [
                [0.2, 0.3, 0.0],
                [-0.2, 0.3, 0.0],
                [-0.2, -0.3, 0.0],
                [0.2, -0.3, 0.0],
            ],
            origin_m: [0.0, 0.0, 0.05],
        }],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parameters_survive_their_xml_and_odd_labels_are_escaped() {
        let mut p = example();
        p.labels = vec!["L<ASI>".into(), "R&ASI".into()];
        p.plates[0].name = "Force-plate \"1\"".into();
        assert_eq!(Parameters::from_xml(&p.to_xml()).unwrap(), p);
    }

    #[test]
    fn a_qtm_style_document_reads_and_broken_ones_say_what_is_missing() {
        let xml = "<QTM_Parameters_Ver_1.25><General><Frequency> 100 </Frequency></General><The_3D><Label><Name>A</Name><RGBColor>1</RGBColor></Label></The_3D><Force><Plate><Force_Plate_Index>2</Force_Plate_Index><Frequency>500</Frequency><Location><Corner1><X>1</X><Y>2</Y><Z>3</Z></Corner1><Corner2><X>1</X><Y>2</Y><Z>3</Z></Corner2><Corner3><X>1</X><Y>2</Y><Z>3</Z></Corner3><Corner4><X>1</X><Y>2</Y><Z>3</Z></Corner4></Location></Plate></Force></QTM_Parameters_Ver_1.25>";
        let p = Parameters::from_xml(xml).unwrap();
        assert_eq!(p.frame_rate_hz, 100.0);
        assert_eq!(p.labels, vec!["A"]);
        assert_eq!(p.plates[0].id, 2);
        assert_eq!(p.plates[0].corners_m[0], [0.001, 0.002, 0.003]);
        let e = Parameters::from_xml(
            &xml.replace("<Corner3>", "<CornerX>")
                .replace("</Corner3>", "</CornerX>"),
        )
        .unwrap_err();
        assert!(e.to_string().contains("lacks <Corner3>"), "{e}");
        assert!(Parameters::from_xml("<a>").is_err());
        let e = Parameters::from_xml(&xml.replace(" 100 ", "fast")).unwrap_err();
        assert!(e.to_string().contains("found \"fast\""), "{e}");
    }
}
