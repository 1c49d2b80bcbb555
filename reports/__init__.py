"""Report data model, Markdown/HTML renderers and figures."""
