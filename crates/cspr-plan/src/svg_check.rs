//! Checks on a rendered plot, computed from its SVG text alone: where each
//! text label's box lies (estimated from its font size and length), which
//! labels overlap, and the tick labels. The plots' own label placement
//! ([`crate::plots`]) uses the same box model, and the tests assert on
//! these checks for every shipped example.

/// Width of one character as a fraction of the font size (sans-serif
/// average, rounded up so the estimate covers wide glyphs).
pub const CHAR_WIDTH_EM: f64 = 0.6;

/// A text label and the box it covers [px, SVG user units].
#[derive(Debug, Clone, PartialEq)]
pub struct TextBox {
    pub text: String,
    pub x0: f64,
    pub y0: f64,
    pub x1: f64,
    pub y1: f64,
    pub font_family: String,
}

impl TextBox {
    /// The box of `text` in a font `size` px high, anchored at `(x, y)` the
    /// way the SVG backend anchors it: `h` is `start`/`middle`/`end`, `dy`
    /// the vertical shift it writes (`0.76em` top, `0.5ex` centre, `-0.5ex` bottom).
    pub fn extent(
        text: &str,
        x: f64,
        y: f64,
        size: f64,
        h: &str,
        dy: &str,
    ) -> (f64, f64, f64, f64) {
        let w = text.chars().count() as f64 * CHAR_WIDTH_EM * size;
        let x0 = match h {
            "middle" => x - 0.5 * w,
            "end" => x - w,
            _ => x,
        };
        let y0 = match dy {
            "0.76em" => y,
            "0.5ex" => y - 0.5 * size,
            "-0.5ex" => y - size,
            // No shift: `y` is the baseline.
            _ => y - 0.8 * size,
        };
        (x0, y0, x0 + w, y0 + size)
    }

    /// The boxes overlap by more than `tol` px on both axes.
    pub fn overlaps(&self, o: &TextBox, tol: f64) -> bool {
        self.x0.max(o.x0) + tol < self.x1.min(o.x1) && self.y0.max(o.y0) + tol < self.y1.min(o.y1)
    }
}

/// Every non-empty `<text>` of `svg` with its box (rotated texts — axis
/// titles — turned with their `rotate(…)` transform).
pub fn text_boxes(svg: &str) -> Result<Vec<TextBox>, String> {
    let doc = roxmltree::Document::parse(svg).map_err(|e| format!("not well-formed XML: {e}"))?;
    let mut out = Vec::new();
    for n in doc.descendants().filter(|n| n.has_tag_name("text")) {
        let text = n.text().unwrap_or("").trim().to_string();
        if text.is_empty() {
            continue;
        }
        let num = |a: &str| n.attribute(a).and_then(|v| v.parse::<f64>().ok());
        let (Some(x), Some(y)) = (num("x"), num("y")) else {
            return Err(format!("text {text:?} has no x/y"));
        };
        let size = num("font-size").unwrap_or(16.0);
        let (mut x0, mut y0, mut x1, mut y1) = TextBox::extent(
            &text,
            x,
            y,
            size,
            n.attribute("text-anchor").unwrap_or("start"),
            n.attribute("dy").unwrap_or(""),
        );
        if let Some(t) = n.attribute("transform") {
            // rotate(a, cx, cy) with a multiple of 90°: turn the box about (cx, cy).
            let inner = t
                .trim()
                .strip_prefix("rotate(")
                .and_then(|s| s.strip_suffix(')'))
                .ok_or_else(|| format!("text {text:?}: unexpected transform {t}"))?;
            let v: Vec<f64> = inner
                .split(',')
                .filter_map(|s| s.trim().parse().ok())
                .collect();
            let [a, cx, cy] = v[..] else {
                return Err(format!("text {text:?}: unexpected transform {t}"));
            };
            let (s, c) = a.to_radians().sin_cos();
            let turn = |px: f64, py: f64| {
                let (dx, dy) = (px - cx, py - cy);
                (cx + c * dx - s * dy, cy + s * dx + c * dy)
            };
            let (p, q) = (turn(x0, y0), turn(x1, y1));
            (x0, x1) = (p.0.min(q.0), p.0.max(q.0));
            (y0, y1) = (p.1.min(q.1), p.1.max(q.1));
        }
        out.push(TextBox {
            text,
            x0,
            y0,
            x1,
            y1,
            font_family: n.attribute("font-family").unwrap_or("").to_string(),
        });
    }
    Ok(out)
}

/// Pairs of texts whose boxes overlap (by more than 1 px each way).
pub fn overlapping_texts(svg: &str) -> Result<Vec<(String, String)>, String> {
    let boxes = text_boxes(svg)?;
    let mut out = Vec::new();
    for (i, a) in boxes.iter().enumerate() {
        for b in &boxes[i + 1..] {
            if a.overlaps(b, 1.0) {
                out.push((a.text.clone(), b.text.clone()));
            }
        }
    }
    Ok(out)
}

/// Texts that read as a negative zero (`-0`, `-0.0`, `−0.00`, …).
pub fn negative_zeros(svg: &str) -> Result<Vec<String>, String> {
    Ok(text_boxes(svg)?
        .into_iter()
        .map(|b| b.text)
        .filter(|t| is_negative_zero(t))
        .collect())
}

/// `s` is a minus sign followed by a zero written with any number of decimals.
pub fn is_negative_zero(s: &str) -> bool {
    let Some(rest) = s.strip_prefix('-').or_else(|| s.strip_prefix('−')) else {
        return false;
    };
    !rest.is_empty() && rest.chars().all(|c| c == '0' || c == '.') && rest.starts_with('0')
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn boxes_follow_the_backend_anchors() {
        let svg = r#"<svg xmlns="http://www.w3.org/2000/svg">
            <text x="10" y="20" dy="0.76em" text-anchor="start" font-size="10">abcde</text>
            <text x="40" y="20" dy="0.76em" text-anchor="end" font-size="10">abcde</text>
            <text x="100" y="100" dy="0.76em" text-anchor="middle" font-size="10" transform="rotate(270, 100, 100)">abcdefghij</text>
        </svg>"#;
        let b = text_boxes(svg).unwrap();
        assert_eq!(
            (b[0].x0, b[0].y0, b[0].x1, b[0].y1),
            (10.0, 20.0, 40.0, 30.0)
        );
        assert_eq!((b[1].x0, b[1].x1), (10.0, 40.0));
        assert!(b[0].overlaps(&b[1], 1.0), "same box");
        // 60 px wide, 10 high, turned upright: 10 wide, 60 high.
        let r = &b[2];
        assert!(((r.x1 - r.x0) - 10.0).abs() < 1e-9 && ((r.y1 - r.y0) - 60.0).abs() < 1e-9);
        assert_eq!(overlapping_texts(svg).unwrap().len(), 1);
    }

    #[test]
    fn negative_zero_is_recognised() {
        for s in ["-0", "-0.0", "−0.00", "-0."] {
            assert!(is_negative_zero(s), "{s}");
        }
        for s in ["0", "-0.1", "-10", "0.0", "-", "-.5"] {
            assert!(!is_negative_zero(s), "{s}");
        }
    }
}
