"""The TUI's tabs, one module each; every pane presents hilstation.bench workflows and holds no workflow logic."""
