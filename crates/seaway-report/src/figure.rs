//! One description of a figure, drawn two ways: SVG (inline in the HTML report, real fonts)
//! and PNG (files for papers and slides, a 5 × 7 bitmap font), so the two never disagree.

use crate::font::GLYPHS;
use seaway_core::canvas::{Canvas, Rgb};
use std::fmt::Write;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Color(pub u8, pub u8, pub u8);

impl Color {
    fn hex(self) -> String {
        format!("#{:02x}{:02x}{:02x}", self.0, self.1, self.2)
    }
    fn rgb(self) -> Rgb {
        [self.0, self.1, self.2]
    }
}

/// Okabe–Ito: distinguishable for the common colour-vision deficiencies.
pub const PALETTE: [Color; 8] = [
    Color(0, 114, 178),
    Color(213, 94, 0),
    Color(0, 158, 115),
    Color(204, 121, 167),
    Color(230, 159, 0),
    Color(86, 180, 233),
    Color(0, 0, 0),
    Color(240, 228, 66),
];
pub const BLACK: Color = Color(0, 0, 0);
pub const WHITE: Color = Color(255, 255, 255);
pub const SEA: Color = Color(232, 241, 250);
pub const LAND: Color = Color(214, 200, 170);
pub const GREY: Color = Color(150, 150, 150);

/// What a figure draws, in data coordinates.
#[derive(Debug, Clone, PartialEq)]
pub enum Item {
    Line {
        pts: Vec<[f64; 2]>,
        color: Color,
        width: f64,
        label: Option<String>,
    },
    /// A shaded band between `lo` and `hi` over `x` (a spread over seeds).
    Band {
        x: Vec<f64>,
        lo: Vec<f64>,
        hi: Vec<f64>,
        color: Color,
    },
    Points {
        pts: Vec<[f64; 2]>,
        color: Color,
        radius: f64,
        label: Option<String>,
    },
    /// A filled ring (land).
    Polygon { ring: Vec<[f64; 2]>, fill: Color },
    Arrow {
        from: [f64; 2],
        to: [f64; 2],
        color: Color,
    },
    /// A labelled point (start, destination).
    Marker {
        at: [f64; 2],
        color: Color,
        label: String,
    },
}

#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// Unique within a report (SVG clip-path ids).
    pub id: String,
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub x_range: [f64; 2],
    pub y_range: [f64; 2],
    pub width: u32,
    pub height: u32,
    pub background: Color,
    pub items: Vec<Item>,
}

const LEFT: f64 = 64.0;
const RIGHT: f64 = 16.0;
const TOP: f64 = 44.0;
const BOTTOM: f64 = 44.0;

impl Figure {
    pub fn new(id: &str, title: &str, x_label: &str, y_label: &str) -> Figure {
        Figure {
            id: id.into(),
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            x_range: [0.0, 1.0],
            y_range: [0.0, 1.0],
            width: 720,
            height: 420,
            background: WHITE,
            items: Vec::new(),
        }
    }

    /// Sets both ranges to the data's extent with a margin (a flat extent gets width 1).
    pub fn fit_ranges(&mut self, margin: f64) {
        let (mut xs, mut ys) = (Vec::new(), Vec::new());
        for it in &self.items {
            match it {
                Item::Line { pts, .. } | Item::Points { pts, .. } => {
                    xs.extend(pts.iter().map(|p| p[0]));
                    ys.extend(pts.iter().map(|p| p[1]));
                }
                Item::Band { x, lo, hi, .. } => {
                    xs.extend(x);
                    ys.extend(lo);
                    ys.extend(hi);
                }
                Item::Polygon { ring, .. } => {
                    xs.extend(ring.iter().map(|p| p[0]));
                    ys.extend(ring.iter().map(|p| p[1]));
                }
                Item::Arrow { from, to, .. } => {
                    xs.extend([from[0], to[0]]);
                    ys.extend([from[1], to[1]]);
                }
                Item::Marker { at, .. } => {
                    xs.push(at[0]);
                    ys.push(at[1]);
                }
            }
        }
        self.x_range = padded(&xs, margin);
        self.y_range = padded(&ys, margin);
    }

    fn plot_w(&self) -> f64 {
        self.width as f64 - LEFT - RIGHT
    }
    fn plot_h(&self) -> f64 {
        self.height as f64 - TOP - BOTTOM
    }
    /// Data to pixel coordinates of the whole picture.
    fn px(&self, p: [f64; 2]) -> (f64, f64) {
        let [x0, x1] = self.x_range;
        let [y0, y1] = self.y_range;
        (
            LEFT + (p[0] - x0) / (x1 - x0) * self.plot_w(),
            TOP + (1.0 - (p[1] - y0) / (y1 - y0)) * self.plot_h(),
        )
    }

    fn legend(&self) -> Vec<(String, Color)> {
        self.items
            .iter()
            .filter_map(|it| match it {
                Item::Line {
                    label: Some(l),
                    color,
                    ..
                }
                | Item::Points {
                    label: Some(l),
                    color,
                    ..
                } => Some((l.clone(), *color)),
                _ => None,
            })
            .collect()
    }

    /// Legend entries in rows under the picture: (x, y of the row's middle, label, colour), and
    /// the height the legend adds.
    fn legend_layout(&self) -> (Vec<(f64, f64, String, Color)>, f64) {
        let mut out = Vec::new();
        let (mut x, mut row) = (LEFT, 0usize);
        for (l, c) in self.legend() {
            let w = l.chars().count() as f64 * 7.0 + 40.0;
            if x + w > self.width as f64 - RIGHT && x > LEFT {
                x = LEFT;
                row += 1;
            }
            out.push((x, self.height as f64 + 8.0 + row as f64 * 18.0, l, c));
            x += w;
        }
        let h = if out.is_empty() {
            0.0
        } else {
            (row + 1) as f64 * 18.0 + 8.0
        };
        (out, h)
    }

    /// Height of the whole picture: the plot and, under it, the legend.
    pub fn total_height(&self) -> u32 {
        self.height + self.legend_layout().1 as u32
    }

    pub fn svg(&self) -> String {
        let (w, h) = (self.width, self.total_height());
        let (pw, ph) = (self.plot_w(), self.plot_h());
        let mut s = String::new();
        let _ = write!(
            s,
            r#"<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {w} {h}" width="{w}" height="{h}" font-family="Helvetica, Arial, sans-serif" font-size="12" role="img" aria-label="{}">"#,
            esc(&self.title)
        );
        let _ = write!(
            s,
            r#"<rect width="{w}" height="{h}" fill="white"/><clipPath id="clip-{id}"><rect x="{LEFT}" y="{TOP}" width="{pw}" height="{ph}"/></clipPath><rect x="{LEFT}" y="{TOP}" width="{pw}" height="{ph}" fill="{}"/>"#,
            self.background.hex(),
            id = esc(&self.id)
        );
        // Grid under the data.
        let (xt, yt) = (ticks(self.x_range, 6), ticks(self.y_range, 5));
        for &t in &xt {
            let (x, _) = self.px([t, self.y_range[0]]);
            let _ = write!(
                s,
                r##"<line x1="{x:.1}" y1="{TOP}" x2="{x:.1}" y2="{:.1}" stroke="#d8d8d8" stroke-width="0.6"/>"##,
                TOP + ph
            );
        }
        for &t in &yt {
            let (_, y) = self.px([self.x_range[0], t]);
            let _ = write!(
                s,
                r##"<line x1="{LEFT}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}" stroke="#d8d8d8" stroke-width="0.6"/>"##,
                LEFT + pw
            );
        }
        let _ = write!(s, r#"<g clip-path="url(#clip-{})">"#, esc(&self.id));
        for it in &self.items {
            self.svg_item(&mut s, it);
        }
        s.push_str("</g>");
        let _ = write!(
            s,
            r#"<rect x="{LEFT}" y="{TOP}" width="{pw}" height="{ph}" fill="none" stroke="black" stroke-width="1"/>"#
        );
        for &t in &xt {
            let (x, _) = self.px([t, self.y_range[0]]);
            let _ = write!(
                s,
                r#"<text x="{x:.1}" y="{:.1}" text-anchor="middle">{}</text>"#,
                TOP + ph + 16.0,
                tick_label(t, &xt)
            );
        }
        for &t in &yt {
            let (_, y) = self.px([self.x_range[0], t]);
            let _ = write!(
                s,
                r#"<text x="{:.1}" y="{:.1}" text-anchor="end">{}</text>"#,
                LEFT - 6.0,
                y + 4.0,
                tick_label(t, &yt)
            );
        }
        let _ = write!(
            s,
            r#"<text x="{:.1}" y="{:.1}" text-anchor="middle">{}</text><text x="{LEFT}" y="{:.1}">{}</text><text x="{:.1}" y="18" text-anchor="middle" font-size="14" font-weight="bold">{}</text>"#,
            LEFT + pw / 2.0,
            self.height as f64 - 8.0,
            esc(&self.x_label),
            TOP - 8.0,
            esc(&self.y_label),
            w as f64 / 2.0,
            esc(&self.title)
        );
        for (x, y, l, c) in self.legend_layout().0 {
            let _ = write!(
                s,
                r#"<line x1="{x:.1}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}" stroke="{}" stroke-width="3"/><text x="{:.1}" y="{:.1}">{}</text>"#,
                x + 18.0,
                c.hex(),
                x + 23.0,
                y + 4.0,
                esc(&l)
            );
        }
        s.push_str("</svg>");
        s
    }

    fn svg_item(&self, s: &mut String, it: &Item) {
        let path = |pts: &mut dyn Iterator<Item = [f64; 2]>| {
            let mut d = String::new();
            for (i, p) in pts.enumerate() {
                let (x, y) = self.px(p);
                let _ = write!(d, "{}{x:.1},{y:.1}", if i == 0 { "M" } else { "L" });
            }
            d
        };
        match it {
            Item::Line {
                pts, color, width, ..
            } => {
                let _ = write!(
                    s,
                    r#"<path d="{}" fill="none" stroke="{}" stroke-width="{width}" stroke-linejoin="round"/>"#,
                    path(&mut pts.iter().copied()),
                    color.hex()
                );
            }
            Item::Band { x, lo, hi, color } => {
                let mut it = x
                    .iter()
                    .zip(hi)
                    .map(|(&a, &b)| [a, b])
                    .chain(x.iter().zip(lo).rev().map(|(&a, &b)| [a, b]));
                let _ = write!(
                    s,
                    r#"<path d="{}Z" fill="{}" fill-opacity="0.22" stroke="none"/>"#,
                    path(&mut it),
                    color.hex()
                );
            }
            Item::Points {
                pts, color, radius, ..
            } => {
                for &p in pts {
                    let (x, y) = self.px(p);
                    let _ = write!(
                        s,
                        r#"<circle cx="{x:.1}" cy="{y:.1}" r="{radius}" fill="{}" fill-opacity="0.6"/>"#,
                        color.hex()
                    );
                }
            }
            Item::Polygon { ring, fill } => {
                let _ = write!(
                    s,
                    r##"<path d="{}Z" fill="{}" stroke="#8a7a5a" stroke-width="0.6"/>"##,
                    path(&mut ring.iter().copied()),
                    fill.hex()
                );
            }
            Item::Arrow { from, to, color } => {
                let ((x0, y0), (x1, y1)) = (self.px(*from), self.px(*to));
                let (hx, hy) = arrow_head(x0, y0, x1, y1);
                let _ = write!(
                    s,
                    r#"<path d="M{x0:.1},{y0:.1}L{x1:.1},{y1:.1}M{:.1},{:.1}L{x1:.1},{y1:.1}L{:.1},{:.1}" fill="none" stroke="{}" stroke-width="1"/>"#,
                    hx[0],
                    hx[1],
                    hy[0],
                    hy[1],
                    color.hex()
                );
            }
            Item::Marker { at, color, label } => {
                let (x, y) = self.px(*at);
                let _ = write!(
                    s,
                    r#"<circle cx="{x:.1}" cy="{y:.1}" r="6" fill="{}" stroke="black"/><text x="{:.1}" y="{:.1}" font-weight="bold">{}</text>"#,
                    color.hex(),
                    x + 9.0,
                    y - 7.0,
                    esc(label)
                );
            }
        }
    }

    pub fn png(&self) -> Canvas {
        let mut c = Canvas::new(
            self.width as usize,
            self.total_height() as usize,
            WHITE.rgb(),
        );
        let (pw, ph) = (self.plot_w(), self.plot_h());
        // Items go onto the plot area's own canvas, which clips them.
        let mut plot = Canvas::new(pw as usize, ph as usize, self.background.rgb());
        let to_plot = |p: [f64; 2]| {
            let (x, y) = self.px(p);
            (x - LEFT, y - TOP)
        };
        let (xt, yt) = (ticks(self.x_range, 6), ticks(self.y_range, 5));
        for &t in &xt {
            let (x, _) = to_plot([t, self.y_range[0]]);
            plot.line(x as i64, 0, x as i64, ph as i64, [216, 216, 216]);
        }
        for &t in &yt {
            let (_, y) = to_plot([self.x_range[0], t]);
            plot.line(0, y as i64, pw as i64, y as i64, [216, 216, 216]);
        }
        for it in &self.items {
            draw_item(&mut plot, it, &to_plot);
        }
        c.blit(&plot, LEFT as usize, TOP as usize);
        c.frame(
            LEFT as i64,
            TOP as i64,
            (LEFT + pw) as i64,
            (TOP + ph) as i64,
            BLACK.rgb(),
        );
        self.draw_labels(&mut c, &xt, &yt);
        c
    }

    /// Tick labels, axis labels, the title and the legend around the plot area.
    fn draw_labels(&self, c: &mut Canvas, xt: &[f64], yt: &[f64]) {
        let ph = self.plot_h();
        let pw = self.plot_w();
        for &t in xt {
            let (x, _) = self.px([t, self.y_range[0]]);
            let l = tick_label(t, xt);
            text(
                c,
                x - text_w(&l, 1) / 2.0,
                TOP + ph + 8.0,
                &l,
                BLACK.rgb(),
                1,
            );
        }
        for &t in yt {
            let (_, y) = self.px([self.x_range[0], t]);
            let l = tick_label(t, yt);
            text(c, LEFT - 6.0 - text_w(&l, 1), y - 3.0, &l, BLACK.rgb(), 1);
        }
        text(
            c,
            LEFT + pw / 2.0 - text_w(&self.x_label, 1) / 2.0,
            self.height as f64 - 16.0,
            &self.x_label,
            BLACK.rgb(),
            1,
        );
        text(c, LEFT, TOP - 14.0, &self.y_label, BLACK.rgb(), 1);
        // Large title where it fits, small otherwise.
        let ts = if text_w(&self.title, 2) <= self.width as f64 - 16.0 {
            2
        } else {
            1
        };
        text(
            c,
            (self.width as f64 / 2.0 - text_w(&self.title, ts) / 2.0).max(4.0),
            if ts == 2 { 6.0 } else { 12.0 },
            &self.title,
            BLACK.rgb(),
            ts,
        );
        for (x, y, l, col) in self.legend_layout().0 {
            c.rect(
                x as i64,
                (y - 1.0) as i64,
                (x + 18.0) as i64,
                (y + 1.0) as i64,
                col.rgb(),
            );
            text(c, x + 23.0, y - 3.0, &l, BLACK.rgb(), 1);
        }
    }
}

/// One item drawn onto the plot area's canvas, `to_plot` mapping data to its pixels.
fn draw_item(plot: &mut Canvas, it: &Item, to_plot: &dyn Fn([f64; 2]) -> (f64, f64)) {
    match it {
        Item::Line {
            pts, color, width, ..
        } => {
            for w in pts.windows(2) {
                let (a, b) = (to_plot(w[0]), to_plot(w[1]));
                thick_line(plot, a, b, *width, color.rgb());
            }
        }
        Item::Band { x, lo, hi, color } => {
            let ring: Vec<(f64, f64)> = x
                .iter()
                .zip(hi)
                .map(|(&a, &b)| to_plot([a, b]))
                .chain(x.iter().zip(lo).rev().map(|(&a, &b)| to_plot([a, b])))
                .collect();
            fill_polygon(plot, &ring, color.rgb(), 0.22);
        }
        Item::Points {
            pts, color, radius, ..
        } => {
            for &p in pts {
                let (x, y) = to_plot(p);
                plot.dot(x as i64, y as i64, radius.round() as i64, color.rgb());
            }
        }
        Item::Polygon { ring, fill } => {
            let r: Vec<(f64, f64)> = ring.iter().map(|&p| to_plot(p)).collect();
            fill_polygon(plot, &r, fill.rgb(), 1.0);
        }
        Item::Arrow { from, to, color } => {
            let (a, b) = (to_plot(*from), to_plot(*to));
            let (hx, hy) = arrow_head(a.0, a.1, b.0, b.1);
            plot.line(a.0 as i64, a.1 as i64, b.0 as i64, b.1 as i64, color.rgb());
            for h in [hx, hy] {
                plot.line(
                    h[0] as i64,
                    h[1] as i64,
                    b.0 as i64,
                    b.1 as i64,
                    color.rgb(),
                );
            }
        }
        Item::Marker { at, color, label } => {
            let (x, y) = to_plot(*at);
            plot.dot(x as i64, y as i64, 6, BLACK.rgb());
            plot.dot(x as i64, y as i64, 5, color.rgb());
            text(plot, x + 9.0, y - 14.0, label, BLACK.rgb(), 1);
        }
    }
}

fn padded(v: &[f64], margin: f64) -> [f64; 2] {
    let lo = v
        .iter()
        .copied()
        .filter(|x| x.is_finite())
        .fold(f64::INFINITY, f64::min);
    let hi = v
        .iter()
        .copied()
        .filter(|x| x.is_finite())
        .fold(f64::NEG_INFINITY, f64::max);
    if !lo.is_finite() {
        return [0.0, 1.0];
    }
    if hi - lo < 1e-12 {
        return [lo - 0.5, hi + 0.5];
    }
    let m = (hi - lo) * margin;
    [lo - m, hi + m]
}

/// "Nice" tick positions (1, 2 or 5 × 10^k apart) inside `r`, about `n` of them.
pub fn ticks(r: [f64; 2], n: usize) -> Vec<f64> {
    let span = r[1] - r[0];
    if !(span.is_finite() && span > 0.0) {
        return Vec::new();
    }
    let raw = span / n.max(1) as f64;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| span / s <= n as f64 + 0.5)
        .unwrap_or(10.0 * mag);
    // k / (1/step) for fractional steps: 57 / 10 is the double nearest 5.7, 57 × 0.1 is not.
    let at = |k: f64| {
        if step < 1.0 {
            k / (1.0 / step).round()
        } else {
            k * step
        }
    };
    let mut k = (r[0] / step).ceil();
    let mut out = Vec::new();
    while at(k) <= r[1] + step * 1e-9 {
        out.push(at(k) + 0.0);
        k += 1.0;
    }
    out
}

fn tick_label(t: f64, all: &[f64]) -> String {
    let step = if all.len() > 1 { all[1] - all[0] } else { 1.0 };
    let decimals = if step >= 1.0 {
        0
    } else {
        (-(step.log10() + 1e-9).floor()) as usize
    };
    format!("{t:.decimals$}")
}

fn arrow_head(x0: f64, y0: f64, x1: f64, y1: f64) -> ([f64; 2], [f64; 2]) {
    let (dx, dy) = (x1 - x0, y1 - y0);
    let len = dx.hypot(dy).max(1e-9);
    let (ux, uy) = (dx / len, dy / len);
    let s = (len * 0.35).min(5.0);
    (
        [x1 - s * (ux - 0.5 * uy), y1 - s * (uy + 0.5 * ux)],
        [x1 - s * (ux + 0.5 * uy), y1 - s * (uy - 0.5 * ux)],
    )
}

fn thick_line(c: &mut Canvas, a: (f64, f64), b: (f64, f64), width: f64, col: Rgb) {
    let r = ((width - 1.0) / 2.0).round().max(0.0) as i64;
    for ox in -r..=r {
        for oy in -r..=r {
            c.line(
                a.0 as i64 + ox,
                a.1 as i64 + oy,
                b.0 as i64 + ox,
                b.1 as i64 + oy,
                col,
            );
        }
    }
}

/// Even-odd scanline fill, blended with what is there at opacity `alpha`.
fn fill_polygon(c: &mut Canvas, ring: &[(f64, f64)], col: Rgb, alpha: f64) {
    if ring.len() < 3 {
        return;
    }
    let y_lo = ring
        .iter()
        .map(|p| p.1)
        .fold(f64::INFINITY, f64::min)
        .max(0.0) as usize;
    let y_hi = (ring
        .iter()
        .map(|p| p.1)
        .fold(f64::NEG_INFINITY, f64::max)
        .ceil() as usize)
        .min(c.height.saturating_sub(1));
    let mut xs = Vec::new();
    for y in y_lo..=y_hi {
        let yc = y as f64 + 0.5;
        xs.clear();
        let mut j = ring.len() - 1;
        for i in 0..ring.len() {
            let (a, b) = (ring[i], ring[j]);
            if (a.1 > yc) != (b.1 > yc) {
                xs.push(a.0 + (yc - a.1) / (b.1 - a.1) * (b.0 - a.0));
            }
            j = i;
        }
        xs.sort_by(f64::total_cmp);
        for pair in xs.chunks_exact(2) {
            let x0 = pair[0].round().max(0.0) as usize;
            let x1 = (pair[1].round().max(0.0) as usize).min(c.width);
            for x in x0..x1 {
                let old = c.get(x, y);
                let mix =
                    |o: u8, n: u8| (o as f64 * (1.0 - alpha) + n as f64 * alpha).round() as u8;
                c.set(
                    x as i64,
                    y as i64,
                    [
                        mix(old[0], col[0]),
                        mix(old[1], col[1]),
                        mix(old[2], col[2]),
                    ],
                );
            }
        }
    }
}

fn glyph(ch: char) -> Option<&'static [u8; 7]> {
    let up = ch.to_uppercase().next().unwrap_or(ch);
    GLYPHS.iter().find(|g| g.0 == up).map(|g| &g.1)
}

fn text_w(s: &str, scale: usize) -> f64 {
    (s.chars().count() * 6 * scale) as f64
}

/// Draws `s` with its top-left corner at (x, y); characters without a glyph draw as a box.
fn text(c: &mut Canvas, x: f64, y: f64, s: &str, col: Rgb, scale: usize) {
    const BOX: [u8; 7] = [
        0b11111, 0b10001, 0b10001, 0b10001, 0b10001, 0b10001, 0b11111,
    ];
    for (i, ch) in s.chars().enumerate() {
        let g = glyph(ch).unwrap_or(&BOX);
        let gx = x as i64 + (i * 6 * scale) as i64;
        for (row, bits) in g.iter().enumerate() {
            for bit in 0..5 {
                if bits & (0b10000 >> bit) != 0 {
                    for sx in 0..scale as i64 {
                        for sy in 0..scale as i64 {
                            c.set(
                                gx + bit as i64 * scale as i64 + sx,
                                y as i64 + (row * scale) as i64 + sy,
                                col,
                            );
                        }
                    }
                }
            }
        }
    }
}

/// Escapes text for XML (SVG and HTML).
pub fn esc(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for ch in s.chars() {
        match ch {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            c => o.push(c),
        }
    }
    o
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_round_and_inside_the_range() {
        assert_eq!(ticks([0.0, 10.0], 5), vec![0.0, 2.0, 4.0, 6.0, 8.0, 10.0]);
        assert_eq!(ticks([78.13, 82.6], 6), vec![79.0, 80.0, 81.0, 82.0]);
        let t = ticks([5.42, 6.03], 6);
        assert_eq!(t, vec![5.5, 5.6, 5.7, 5.8, 5.9, 6.0]);
        assert_eq!(tick_label(5.5, &t), "5.5");
        assert!(ticks([1.0, 1.0], 5).is_empty());
    }

    #[test]
    fn png_and_svg_draw_the_same_line_in_the_same_place() {
        let mut f = Figure::new("t", "T", "x", "y");
        f.items.push(Item::Line {
            pts: vec![[0.0, 0.0], [1.0, 1.0]],
            color: PALETTE[1],
            width: 1.0,
            label: Some("a & b".into()),
        });
        f.x_range = [0.0, 1.0];
        f.y_range = [0.0, 1.0];
        let svg = f.svg();
        assert!(svg.contains("a &amp; b"), "labels are escaped");
        // The line's midpoint in pixels: it is drawn in the PNG there.
        let (x, y) = f.px([0.5, 0.5]);
        let png = f.png();
        let near =
            (-1..=1).any(|d: i64| png.get((x as i64 + d) as usize, y as usize) == PALETTE[1].rgb());
        assert!(near, "the PNG has the line at ({x}, {y})");
        assert!(svg.contains(&format!(
            "M{:.1},{:.1}",
            f.px([0.0, 0.0]).0,
            f.px([0.0, 0.0]).1
        )));
    }

    #[test]
    fn polygons_fill_their_inside_only() {
        let mut c = Canvas::new(20, 20, [255, 255, 255]);
        fill_polygon(
            &mut c,
            &[(2.0, 2.0), (12.0, 2.0), (12.0, 12.0), (2.0, 12.0)],
            [0, 0, 0],
            1.0,
        );
        assert_eq!(c.get(7, 7), [0, 0, 0]);
        assert_eq!(c.get(15, 15), [255, 255, 255]);
        assert_eq!(c.get(1, 7), [255, 255, 255]);
    }
}
