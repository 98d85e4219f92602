# OpenCap / LaiUhlrich2022 marker set on the full-body tree (components/fullbody/parameters.py).
# position: metres in the segment's frame (x anterior, y up, z right) for the de Leva reference
# subject (1.741 m, every scale 1); scaled with the segment. Left markers are the right ones
# mirrored (z negated). Anatomical markers define the joint angles; technical ones (clusters)
# are placed wherever the skin took them. Every marker but the joint centres is moved onto
# the recording (components/fullbody/reconstruction.py, calibrate).
# The anatomical positions follow the segment conventions of the OpenSim full-body models
# (Rajagopal 2016, Lai 2017, LaiUhlrich 2022), so that the angles compare with their .mot files.
name: opencap
mirror: {right: ["r_", "R_", "r."], left: ["L_", "L_", "L."]}
markers:
  # pelvis: origin midway between the hip joint centres
  R_HJC: {segment: pelvis, position: [0.0, 0.0, 0.077], joint_centre: true}
  r.ASIS: {segment: pelvis, position: [0.084, 0.088, 0.128]}
  r.PSIS: {segment: pelvis, position: [-0.098, 0.103, 0.050]}
  # femur: origin at the hip joint centre
  r_knee: {segment: femur, position: [0.008, -0.417, 0.050]}
  r_thigh1: {segment: femur, position: [0.06, -0.30, 0.05], technical: true}
  r_thigh2: {segment: femur, position: [0.06, -0.25, 0.06], technical: true}
  r_thigh3: {segment: femur, position: [0.06, -0.20, 0.05], technical: true}
  r_thigh4: {segment: femur, position: [0.04, -0.25, 0.07], technical: true}
  r_thigh5: {segment: femur, position: [0.07, -0.15, 0.05], technical: true}
  # tibia: origin at the knee joint centre
  r_ankle: {segment: tibia, position: [-0.007, -0.419, 0.047]}
  r_shank_antsup: {segment: tibia, position: [0.03, -0.12, 0.03], technical: true}
  r_sh2: {segment: tibia, position: [0.01, -0.20, 0.05], technical: true}
  r_sh3: {segment: tibia, position: [0.01, -0.25, 0.05], technical: true}
  r_sh4: {segment: tibia, position: [0.01, -0.30, 0.05], technical: true}
  # foot: origin at the ankle joint centre
  r_calc: {segment: foot, position: [-0.080, -0.027, -0.011]}
  r_toe: {segment: foot, position: [0.131, -0.024, 0.001]}
  r_5meta: {segment: foot, position: [0.087, -0.041, 0.061]}
  # torso: origin at the lumbar joint
  C7: {segment: torso, position: [-0.080, 0.420, 0.0]}
  R_Shoulder: {segment: torso, position: [0.0, 0.418, 0.142]}
  R_Sternum: {segment: torso, position: [0.046, 0.385, 0.025]}
  # humerus: origin at the shoulder (gleno-humeral) joint centre
  R_elbow_lat: {segment: humerus, position: [0.0, -0.274, 0.044]}
  R_elbow_med: {segment: humerus, position: [0.0, -0.274, -0.044]}
  R_humerus: {segment: humerus, position: [0.0, -0.15, 0.04], technical: true}
  # forearm: origin at the elbow joint centre (palms forward: the radius lateral)
  R_wrist_radius: {segment: forearm, position: [0.0, -0.262, 0.025]}
  R_wrist_ulna: {segment: forearm, position: [0.0, -0.262, -0.022]}
  R_forearm: {segment: forearm, position: [0.0, -0.12, 0.03], technical: true}
# Each scale group's factor is the median measured distance of these marker pairs over the
# model's distance in the neutral pose (both sides where the names are mirrored).
scale_pairs:
  pelvis: [[R_HJC, L_HJC]]
  torso: [[C7, R_HJC], [C7, L_HJC]]
  thigh: [[R_HJC, r_knee]]
  shank: [[r_knee, r_ankle]]
  foot: [[r_calc, r_toe]]
  upper_arm: [[R_Shoulder, R_elbow_lat]]
  forearm: [[R_elbow_lat, R_wrist_radius]]
