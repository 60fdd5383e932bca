//! plotters' SVG writer with each element tagged by what it draws: the curve it belongs to (as
//! `class="curve{k}"`, which the page's toggles hide and show) and a tooltip (`<title>`). The
//! drawing code says what it is drawing ([`Tags`]) before it draws; every element is still
//! written by plotters' own `SVGBackend`, one element at a time, and the tag goes onto that one
//! element. So the SVG is plotters' except for the tags, and no element is recognised afterwards
//! by its colour or width.

use plotters::prelude::SVGBackend;
use plotters_backend::{
    BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingBackend, DrawingErrorKind,
};
use std::cell::RefCell;
use std::collections::VecDeque;
use std::rc::Rc;

/// What the elements drawn next belong to.
#[derive(Debug, Default)]
pub(crate) struct Tag {
    /// The curve (its index in the figure), written as `class="curve{k}"`.
    pub curve: Option<usize>,
    /// The tooltip of each line drawn (a data line: its label and note).
    pub line_title: Option<String>,
    /// The tooltips of the circles drawn next, one each, in order (the hover points' values).
    pub point_titles: VecDeque<String>,
}

/// The drawing code's handle on the tag (shared with the backend; a drawing on another
/// backend sets it for nothing).
pub(crate) type Tags = Rc<RefCell<Tag>>;

/// What kind of element a backend call writes, for which tooltip it takes.
#[derive(Clone, Copy, PartialEq)]
enum Element {
    Line,
    Circle,
    Other,
}

/// The tagging SVG backend: writes into `out` what plotters' `SVGBackend` would, plus the tags.
pub(crate) struct TaggedSvg<'a> {
    out: &'a mut String,
    size: (u32, u32),
    tags: Tags,
    /// Bytes of the document's opening `<svg …>` line, which each element's own writer repeats.
    head: usize,
    done: bool,
}

/// The closing tag plotters writes when a drawing is presented.
const END: &str = "</svg>\n";

impl<'a> TaggedSvg<'a> {
    /// A drawing of `size` pixels into `out`, tagged by `tags`.
    pub fn new(out: &'a mut String, size: (u32, u32), tags: Tags) -> Self {
        {
            let _ = SVGBackend::with_string(out, size);
        }
        // The empty document is the opening line and the closing tag.
        out.truncate(out.len() - END.len());
        let head = out.len();
        TaggedSvg {
            out,
            size,
            tags,
            head,
            done: false,
        }
    }

    /// Writes one element with plotters' writer, then its tag.
    fn element(
        &mut self,
        kind: Element,
        draw: impl FnOnce(&mut SVGBackend) -> Result<(), DrawingErrorKind<std::io::Error>>,
    ) -> Result<(), DrawingErrorKind<std::io::Error>> {
        let mut one = String::new();
        {
            let mut b = SVGBackend::with_string(&mut one, self.size);
            draw(&mut b)?;
            b.present()?;
        }
        let Some(written) = one.get(self.head..one.len() - END.len()) else {
            return Ok(());
        };
        if written.is_empty() {
            return Ok(());
        }
        let mut tag = self.tags.borrow_mut();
        let title = match kind {
            Element::Line => tag.line_title.clone(),
            Element::Circle => tag.point_titles.pop_front(),
            Element::Other => None,
        };
        self.out
            .push_str(&with_tag(written, tag.curve, title.as_deref()));
        Ok(())
    }
}

/// One element as plotters wrote it (`<name attributes/>` and a newline) with the class of
/// `curve` after its name and `title` inside it.
fn with_tag(element: &str, curve: Option<usize>, title: Option<&str>) -> String {
    let name_end = element.find([' ', '>']).unwrap_or(element.len());
    let (open, rest) = element.split_at(name_end);
    let class = curve
        .map(|k| format!(" class=\"curve{k}\""))
        .unwrap_or_default();
    match (title, rest.strip_suffix("/>\n")) {
        (Some(t), Some(attributes)) => {
            let title = maud::html! { title { (t) } }.into_string();
            format!("{open}{class}{attributes}>{title}</{}>\n", &open[1..])
        }
        _ => format!("{open}{class}{rest}"),
    }
}

impl DrawingBackend for TaggedSvg<'_> {
    type ErrorType = std::io::Error;

    fn get_size(&self) -> (u32, u32) {
        self.size
    }

    fn ensure_prepared(&mut self) -> Result<(), DrawingErrorKind<std::io::Error>> {
        Ok(())
    }

    fn present(&mut self) -> Result<(), DrawingErrorKind<std::io::Error>> {
        if !self.done {
            self.out.push_str(END);
            self.done = true;
        }
        Ok(())
    }

    fn draw_pixel(
        &mut self,
        point: BackendCoord,
        color: BackendColor,
    ) -> Result<(), DrawingErrorKind<std::io::Error>> {
        self.element(Element::Other, |b| b.draw_pixel(point, color))
    }

    fn draw_line<S: BackendStyle>(
        &mut self,
        from: BackendCoord,
        to: BackendCoord,
        style: &S,
    ) -> Result<(), DrawingErrorKind<std::io::Error>> {
        self.element(Element::Other, |b| b.draw_line(from, to, style))
    }

    fn draw_rect<S: BackendStyle>(
        &mut self,
        upper_left: BackendCoord,
        bottom_right: BackendCoord,
        style: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<std::io::Error>> {
        self.element(Element::Other, |b| {
            b.draw_rect(upper_left, bottom_right, style, fill)
        })
    }

    fn draw_path<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        path: I,
        style: &S,
    ) -> Result<(), DrawingErrorKind<std::io::Error>> {
        self.element(Element::Line, |b| b.draw_path(path, style))
    }

    fn fill_polygon<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        path: I,
        style: &S,
    ) -> Result<(), DrawingErrorKind<std::io::Error>> {
        self.element(Element::Other, |b| b.fill_polygon(path, style))
    }

    fn draw_circle<S: BackendStyle>(
        &mut self,
        center: BackendCoord,
        radius: u32,
        style: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<std::io::Error>> {
        self.element(Element::Circle, |b| {
            b.draw_circle(center, radius, style, fill)
        })
    }

    fn draw_text<S: BackendTextStyle>(
        &mut self,
        text: &str,
        style: &S,
        pos: BackendCoord,
    ) -> Result<(), DrawingErrorKind<std::io::Error>> {
        self.element(Element::Other, |b| b.draw_text(text, style, pos))
    }
}

impl Drop for TaggedSvg<'_> {
    fn drop(&mut self) {
        let _ = self.present();
    }
}

#[cfg(test)]
mod tests {
    use super::{Tag, TaggedSvg, Tags};
    use plotters::prelude::*;

    #[test]
    fn an_untagged_drawing_is_byte_for_byte_plotters() {
        fn draw<DB: DrawingBackend>(root: DrawingArea<DB, plotters::coord::Shift>)
        where
            DB::ErrorType: 'static,
        {
            root.fill(&WHITE).unwrap();
            root.draw(&Circle::new((20, 20), 5, RED.filled())).unwrap();
            root.draw(&PathElement::new(
                vec![(0, 0), (30, 40)],
                BLUE.stroke_width(2),
            ))
            .unwrap();
            root.draw(&Text::new("a <b> & 'c'", (5, 5), ("sans-serif", 12)))
                .unwrap();
            root.present().unwrap();
        }
        crate::figures::register_font();
        let mut plain = String::new();
        draw(SVGBackend::with_string(&mut plain, (60, 50)).into_drawing_area());
        let mut tagged = String::new();
        draw(TaggedSvg::new(&mut tagged, (60, 50), Tags::default()).into_drawing_area());
        assert_eq!(tagged, plain);
    }

    #[test]
    fn each_element_takes_the_tag_it_was_drawn_under() {
        let tags = Tags::default();
        let mut svg = String::new();
        {
            let root = TaggedSvg::new(&mut svg, (60, 50), tags.clone()).into_drawing_area();
            *tags.borrow_mut() = Tag {
                curve: Some(3),
                line_title: Some("S01 <1.2 Hz>".into()),
                point_titles: ["p1".to_string(), "p2".to_string()].into(),
            };
            root.draw(&Circle::new((20, 20), 5, RED.filled())).unwrap();
            root.draw(&Circle::new((30, 20), 5, RED.filled())).unwrap();
            root.draw(&PathElement::new(
                vec![(0, 0), (30, 40)],
                RED.stroke_width(2),
            ))
            .unwrap();
            *tags.borrow_mut() = Tag::default();
            root.draw(&PathElement::new(vec![(0, 0), (9, 9)], RED.stroke_width(2)))
                .unwrap();
            root.present().unwrap();
        }
        let lines: Vec<&str> = svg.lines().collect();
        assert!(
            lines[1].starts_with("<circle class=\"curve3\" cx=\"20\""),
            "{svg}"
        );
        assert!(lines[1].ends_with("><title>p1</title></circle>"), "{svg}");
        assert!(lines[2].ends_with("><title>p2</title></circle>"), "{svg}");
        assert!(
            lines[3].starts_with("<polyline class=\"curve3\" ")
                && lines[3].ends_with("><title>S01 &lt;1.2 Hz&gt;</title></polyline>"),
            "{svg}"
        );
        // Drawn after the tag was cleared: plotters' element as it is.
        assert!(
            lines[4].starts_with("<polyline fill=") && lines[4].ends_with("/>"),
            "{svg}"
        );
        assert_eq!(lines.last(), Some(&"</svg>"));
    }
}
