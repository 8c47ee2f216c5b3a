# Compact maps, "only what the scene needs" (issue 12; README "Compact maps by the growth stop"):
#   odgs train --log LOG --init LOG/points3d.ply --budget-seconds 600 --config config/compact.yaml --out OUT
# Keys not given here keep config/default.yaml's values. Growth stops once a doubling of the
# Gaussians buys less than 0.02 of training loss (measured 10-minute runs, one core each: oa-ego-A
# 59.8k Gaussians at 35.69 dB held-out against 216k at 37.49; oa-roam-A 84.6k at 34.61 against 261k
# at 36.15), and perspective views are evaluated through the ERP projection the map was fitted
# with (30.90 / 30.60 dB, where the direct pinhole projection of these maps gives 28.82 / 27.77).
train:
  densify:
    growth_stop_gain: 0.02
  render:
    pinhole_via_erp: 2.0
