# Vicon Plug-in Gait (full body) on the full-body tree, with the modelled hip joint centres
# exported (RHJC/LHJC are outputs of the Plug-in Gait model). Same frames and reference
# subject as opencap.yaml (x anterior, y up, z right; metres, de Leva's 1.741 m subject).
# The wands and the back marker are technical; the head and finger markers make the neck
# and wrists observable.
name: plug_in_gait
mirror: {right: ["R"], left: ["L"]}
markers:
  RHJC: {segment: pelvis, position: [0.0, 0.0, 0.077], joint_centre: true}
  RASI: {segment: pelvis, position: [0.084, 0.088, 0.128]}
  RPSI: {segment: pelvis, position: [-0.098, 0.103, 0.050]}
  RKNE: {segment: femur, position: [0.008, -0.417, 0.050]}      # lateral epicondyle
  RTHI: {segment: femur, position: [0.0, -0.25, 0.09], technical: true}
  RANK: {segment: tibia, position: [-0.007, -0.419, 0.047]}     # lateral malleolus
  RTIB: {segment: tibia, position: [0.0, -0.25, 0.07], technical: true}
  RHEE: {segment: foot, position: [-0.080, -0.027, 0.0]}        # calcaneus, posterior
  RTOE: {segment: foot, position: [0.131, -0.024, 0.0]}         # second metatarsal head
  C7: {segment: torso, position: [-0.080, 0.420, 0.0]}
  T10: {segment: torso, position: [-0.100, 0.215, 0.0]}
  CLAV: {segment: torso, position: [0.046, 0.390, 0.0]}         # jugular notch
  STRN: {segment: torso, position: [0.100, 0.215, 0.0]}         # xiphoid process
  RBAK: {segment: torso, position: [-0.100, 0.330, 0.080], technical: true}  # (no LBAK in the set)
  RSHO: {segment: torso, position: [0.0, 0.418, 0.142]}         # acromio-clavicular joint
  RUPA: {segment: humerus, position: [0.0, -0.15, 0.05], technical: true}
  RELB: {segment: humerus, position: [0.0, -0.274, 0.044]}      # lateral epicondyle
  RFRM: {segment: forearm, position: [0.0, -0.12, 0.04], technical: true}
  RWRA: {segment: forearm, position: [0.0, -0.262, 0.025]}      # radial styloid
  RWRB: {segment: forearm, position: [0.0, -0.262, -0.022]}     # ulnar styloid
  RFIN: {segment: hand, position: [-0.010, -0.075, 0.020]}      # second metacarpal head
  RFHD: {segment: head, position: [0.070, 0.140, 0.060]}
  RBHD: {segment: head, position: [-0.080, 0.120, 0.060]}
scale_pairs:
  pelvis: [[RHJC, LHJC]]
  torso: [[C7, RHJC], [C7, LHJC]]
  thigh: [[RHJC, RKNE]]
  shank: [[RKNE, RANK]]
  foot: [[RHEE, RTOE]]
  upper_arm: [[RSHO, RELB]]
  forearm: [[RELB, RWRA]]
