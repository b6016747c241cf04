# train: see DESIGN.md
