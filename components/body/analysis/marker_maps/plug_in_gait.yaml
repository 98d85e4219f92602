# Vicon Plug-in Gait, with the modelled hip joint centres exported (LHJC/RHJC are outputs of
# the Plug-in Gait model, not physical markers). Each landmark is the mean of its markers.
name: plug_in_gait
landmarks:
  ankle: [RANK, LANK]              # lateral malleoli
  knee: [RKNE, LKNE]               # lateral femoral epicondyles
  hip: [RHJC, LHJC]                # hip joint centres
  shoulder: [RSHO, LSHO]           # acromio-clavicular joints
