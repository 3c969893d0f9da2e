# Bite-force capacity over incisor opening x lateral deviation (jaw-lab study config/studies/bite_force_map.yaml).
# Grid postures: hinge about the right condyle, then rotation about the bite-plane normal through it
# (jaw_tasks/study/postures.py); opening 0 reproduces the data's IP, DEV10 and DEV15 exactly.
# Opened postures clench on a bolus: the bite plane moved to the molar (model.bite_plane_offset_m).
study: bite_force_map
kind: bite_force_map
seed: 0
patients:
  - name: paper                 # the data README's recommended hemi model
  - name: masseter_half         # the same patient with the superficial masseter limited to 50 %
    bounds: {RSM: [0.0, 0.5]}
grid:
  opening_mm: {range: {start: 0.0, stop: 10.0, num: 5}}      # 0, 2.5, 5, 7.5, 10 mm
  deviation_mm: {range: {start: 0.0, stop: 15.0, num: 7}}    # 0, 2.5, ..., 15 mm to the left
save_series: false
