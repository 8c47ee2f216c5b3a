# Refit of a compact export (README "Compact maps"): after
#   odgs export --map M.ply --out SMALL.ply --sh-degree 1
# run
#   odgs train --log LOG --init SMALL.ply --iterations 1000 --config config/refit_sh1.yaml --out REFIT
# Keys not given here keep config/default.yaml's values. The colours (DC and the degree-1 band),
# opacities, scales and rotations adapt to the bands dropped; positions barely move and the count
# stays (no densification, opacity reset or weight pruning). sh_degree must equal the export's.
train:
  sh_degree: 1
  lr:
    mean: 1.6e-6
    mean_final: 1.6e-7
  densify:
    start_iteration: 1000000
    stop_iteration: 1000000
    opacity_reset_interval: 0
    weight_prune_interval: 0
