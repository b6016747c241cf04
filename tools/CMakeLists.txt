# tools: see DESIGN.md
