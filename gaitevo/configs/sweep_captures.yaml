# gaitevo sweep configs/sweep_captures.yaml
# Every walk of the shared captures and the built-in gait on the QRIO, with the
# GPU recipe, as one batch: the seven references differ, so the group's
# episodes each read their own member's tables; every member stops at its own
# robust walker (the others go on) and is exported as `gaitevo run gpu` would.
base: gpu.yaml
zip:
  reference.files:
    - []                                                      # the built-in gait
    - [cmu:35_01]                                             # CMU 35_01, ASF + AMC
    - [data:mocap/cmu/02_01.bvh]                              # CMU 02_01, BVH
    - [data:mocap/more/16.asf, data:mocap/more/16_15.amc]     # CMU 16_15, ASF + AMC
    - [data:mocap/more/dataset-1_walk_normal_001.bvh]         # Bandai-Namco 1
    - [data:mocap/more/dataset-2_walk_normal_001.bvh]         # Bandai-Namco 2
    - [data:mocap/more/0007_Walking001.bvh]                   # SFU 0007, in circles
