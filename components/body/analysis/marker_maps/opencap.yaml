# OpenCap / LaiUhlrich2022 marker set: each model landmark is the mean of the listed markers
# (left and right sides, since the model lumps both legs). Joint-centre markers are preferred
# where the set has them (R_HJC / L_HJC are regressed hip joint centres).
name: opencap
landmarks:
  ankle: [r_ankle, L_ankle]        # lateral malleoli
  knee: [r_knee, L_knee]           # lateral femoral epicondyles
  hip: [R_HJC, L_HJC]              # hip joint centres
  shoulder: [R_Shoulder, L_Shoulder]
