//! What comzmp reads of QTM's parameters (the XML reply to `GetParameters 3D 6D`): the labels of
//! the 3D markers and the names of the 6D bodies, in the order of the data frames' items.

/// The names of a stream's markers and bodies.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct StreamNames {
    /// 3D labels, in the order of the 3D component's markers.
    pub markers: Vec<String>,
    /// 6D body names, in the order of the 6D component's bodies.
    pub bodies: Vec<String>,
}

/// The names in QTM's parameters XML.
pub fn stream_names(xml: &str) -> Result<StreamNames, String> {
    let doc = roxmltree::Document::parse(xml)
        .map_err(|e| format!("QTM's parameters are no XML ({e})"))?;
    let names_of = |section: &str, item: &str| -> Vec<String> {
        doc.descendants()
            .filter(|n| n.has_tag_name(section))
            .flat_map(|s| s.children().filter(move |n| n.has_tag_name(item)))
            .map(|n| {
                n.children()
                    .find(|c| c.has_tag_name("Name"))
                    .and_then(|c| c.text())
                    .unwrap_or("")
                    .trim()
                    .to_string()
            })
            .collect()
    };
    Ok(StreamNames {
        markers: names_of("The_3D", "Label"),
        bodies: names_of("The_6D", "Body"),
    })
}

/// Where the live COM comes from in a QTM stream.
#[derive(Debug, Clone, PartialEq)]
pub enum ComPoint {
    /// A labelled 3D marker (e.g. a model's COM exported as a virtual marker).
    Marker(usize),
    /// A 6D rigid body's origin.
    Body(usize),
}

/// Find `name` among the markers, then the bodies (exact match, then ignoring case).
pub fn find_com(names: &StreamNames, name: &str) -> Result<ComPoint, String> {
    let find = |v: &[String]| {
        v.iter()
            .position(|n| n == name)
            .or_else(|| v.iter().position(|n| n.eq_ignore_ascii_case(name)))
    };
    if let Some(i) = find(&names.markers) {
        return Ok(ComPoint::Marker(i));
    }
    if let Some(i) = find(&names.bodies) {
        return Ok(ComPoint::Body(i));
    }
    let list = |v: &[String]| {
        if v.is_empty() {
            "none".to_string()
        } else {
            v.join(", ")
        }
    };
    Err(format!(
        "--qtm-com {name:?}: QTM streams no marker or 6D body of that name (markers: {}; bodies: {}); name one of them",
        list(&names.markers),
        list(&names.bodies)
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    const XML: &str = r#"<QTM_Parameters_Ver_1.20>
  <The_3D>
    <AxisUpwards>+Z</AxisUpwards>
    <Labels>2</Labels>
    <Label><Name>LASI</Name><RGBColor>255</RGBColor></Label>
    <Label><Name>CentreOfMass</Name><RGBColor>0</RGBColor></Label>
  </The_3D>
  <The_6D>
    <Bodies>1</Bodies>
    <Body><Name>Pelvis</Name><Color R="1" G="0" B="0"/></Body>
  </The_6D>
</QTM_Parameters_Ver_1.20>"#;

    #[test]
    fn names_come_in_stream_order_and_the_com_is_found_by_name() {
        let n = stream_names(XML).unwrap();
        assert_eq!(n.markers, vec!["LASI", "CentreOfMass"]);
        assert_eq!(n.bodies, vec!["Pelvis"]);
        assert_eq!(find_com(&n, "CentreOfMass"), Ok(ComPoint::Marker(1)));
        assert_eq!(find_com(&n, "centreofmass"), Ok(ComPoint::Marker(1)));
        assert_eq!(find_com(&n, "Pelvis"), Ok(ComPoint::Body(0)));
        let e = find_com(&n, "COM").unwrap_err();
        assert!(
            e.contains("LASI, CentreOfMass") && e.contains("Pelvis"),
            "{e}"
        );
        assert!(stream_names("<a><b></a>").is_err());
    }
}
