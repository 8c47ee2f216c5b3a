# Compact maps, "only what the scene needs" (issue 12; README "Compact maps by the growth stop"):
#   odgs train --log LOG --init LOG/points3d.ply --budget-seconds 600 --config config/compact.yaml --out OUT
# Keys not given here keep config/default.yaml's values. Growth stops once a doubling of the
# Gaussians buys less than 0.02 of training loss (measured 10-minute runs alone: oa-ego-A 61.8k
# Gaussians at 35.89 dB held-out against 240k at 38.89 by default; oa-roam-A 75.9k at 35.27 against
# 316k at 36.61), and perspective views are evaluated through the ERP projection the map was fitted
# with (31.03 / 31.09 dB, where the direct pinhole projection of these maps gives 29.04 / 27.89).
train:
  densify:
    growth_stop_gain: 0.02
  render:
    pinhole_via_erp: 2.0
