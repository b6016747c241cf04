# port: see DESIGN.md
