//! The one family of report templates: `templates/base.html` (the page and
//! the one style sheet, `templates/report.css`) that every report.html
//! extends, and [`Page`], the generic report of `lagrangen simulate` and
//! `lagrangen lqr`, rendered to report.md and report.html from the same
//! content. The paper job's templates extend the same base
//! (`verify/paper/askama.toml` adds this crate's template folder).

use askama::Template;

use crate::mathml::Block;

/// A label and its value (a row of a two-column table).
#[derive(Debug, Clone)]
pub struct Fact {
    /// What the value is.
    pub label: String,
    /// The value, with its unit.
    pub value: String,
}

impl Fact {
    /// A fact.
    pub fn new(label: impl Into<String>, value: impl Into<String>) -> Fact {
        Fact { label: label.into(), value: value.into() }
    }
}

/// A figure: its SVG inlined in the HTML, its files linked from Markdown.
#[derive(Debug, Clone)]
pub struct FigureView {
    /// The file key (`<key>.svg`, `<key>.png`) and the HTML anchor `fig-<key>`.
    pub key: String,
    /// Title.
    pub title: String,
    /// Caption.
    pub caption: String,
    /// SVG file name.
    pub svg_file: String,
    /// PNG file name.
    pub png_file: String,
    /// The SVG document (its XML declaration removed, so that it inlines).
    pub svg: String,
}

impl FigureView {
    /// The figure written as `<key>.svg` and `<key>.png`, with the SVG text.
    pub fn new(key: &str, title: impl Into<String>, caption: impl Into<String>, svg: &str) -> FigureView {
        let svg = svg.trim_start();
        let svg = if svg.starts_with("<?xml") { svg.find("?>").map_or(svg, |k| &svg[k + 2..]).trim_start() } else { svg };
        FigureView { key: key.to_string(), title: title.into(), caption: caption.into(), svg_file: format!("{key}.svg"), png_file: format!("{key}.png"), svg: svg.to_string() }
    }
}

/// A table with a header.
#[derive(Debug, Clone)]
pub struct TableView {
    /// Column titles, with units.
    pub header: Vec<String>,
    /// Rows of cells.
    pub rows: Vec<Vec<String>>,
}

/// What a section holds, in order.
#[derive(Debug, Clone)]
pub enum Item {
    /// A paragraph.
    Para(String),
    /// A two-column table of labels and values.
    Facts(Vec<Fact>),
    /// A table.
    Table(TableView),
    /// Preformatted text.
    Pre(String),
    /// A displayed formula (typeset as MathML in HTML, a ```` ```math ````
    /// block in Markdown).
    Math(Block),
    /// A figure.
    Figure(FigureView),
    /// A block of HTML made by lagrangen (an animation), and what report.md
    /// shows instead.
    Html {
        /// Well-formed HTML, inlined as it is.
        html: String,
        /// Markdown.
        markdown: String,
    },
}

impl Item {
    /// A displayed formula from LaTeX math.
    pub fn math(latex: impl Into<String>) -> Item {
        Item::Math(Block::Math(latex.into()))
    }
}

/// A section with an anchor.
#[derive(Debug, Clone)]
pub struct Section {
    /// The anchor (`#id`) of the table of contents.
    pub id: String,
    /// Title.
    pub title: String,
    /// Contents.
    pub items: Vec<Item>,
}

impl Section {
    /// An empty section.
    pub fn new(id: &str, title: impl Into<String>) -> Section {
        Section { id: id.to_string(), title: title.into(), items: Vec::new() }
    }

    /// Adds an item.
    #[must_use]
    pub fn with(mut self, item: Item) -> Section {
        self.items.push(item);
        self
    }
}

/// A report: a title, a lead, a summary box, sections (with a table of
/// contents when there are several).
#[derive(Debug, Clone, Default)]
pub struct Page {
    /// Title (plain text).
    pub title: String,
    /// Paragraphs under the title.
    pub lead: Vec<String>,
    /// The summary box at the top.
    pub summary: Vec<Fact>,
    /// The sections.
    pub sections: Vec<Section>,
}

#[derive(Template)]
#[template(path = "page.html")]
struct PageHtml<'a> {
    p: &'a Page,
}

#[derive(Template)]
#[template(path = "page.md", escape = "none")]
struct PageMd<'a> {
    p: &'a Page,
}

/// The template's filters.
mod filters {
    /// A Markdown table cell: `|` escaped, line breaks as spaces.
    #[askama::filter_fn]
    #[allow(clippy::unnecessary_wraps)]
    pub fn cell<T: std::fmt::Display>(s: T, _: &dyn askama::Values) -> askama::Result<String> {
        Ok(s.to_string().replace('|', "\\|").replace('\n', " "))
    }
}

impl Page {
    /// report.html: self-contained (SVGs inline, math as MathML, no script).
    ///
    /// # Errors
    /// When the template fails (a bug of lagrangen).
    pub fn html(&self) -> Result<String, askama::Error> {
        PageHtml { p: self }.render()
    }

    /// report.md: the same content; formulas in ```` ```math ```` blocks.
    ///
    /// # Errors
    /// When the template fails (a bug of lagrangen).
    pub fn markdown(&self) -> Result<String, askama::Error> {
        PageMd { p: self }.render()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn html_and_markdown_carry_the_same_content() {
        let page = Page {
            title: "LQR of `x`".into(),
            lead: vec!["A lead.".into()],
            summary: vec![Fact::new("closed loop", "converges")],
            sections: vec![
                Section::new("design", "Design").with(Item::math("K = \\begin{bmatrix} 1 & 2 \\end{bmatrix}")).with(Item::Facts(vec![Fact::new("a|b", "1")])),
                Section::new("run", "Run").with(Item::Table(TableView { header: vec!["t [s]".into()], rows: vec![vec!["0".into()]] })),
            ],
        };
        let html = page.html().unwrap();
        assert!(html.contains("<style>") && html.contains("table.wide"), "the shared style sheet");
        assert!(html.contains("<math display=\"block\">") && html.contains("<mtable>"));
        assert!(html.contains("<a href=\"#design\">Design</a>") && html.contains("<section id=\"run\">"));
        assert!(html.contains("LQR of `x`") && !html.contains("<script"));
        let md = page.markdown().unwrap();
        assert!(md.contains("```math\nK = \\begin{bmatrix} 1 & 2 \\end{bmatrix}\n```"), "{md}");
        assert!(md.contains("| a\\|b | 1 |"), "{md}");
        assert!(md.contains("| closed loop | converges |"), "{md}");
    }
}
