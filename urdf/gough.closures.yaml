# gough_pin loop closures and limits for gough.urdf (SI; cones in deg)
closed_loop:
- [leg1_tip, platform_anchor_1]
- [leg2_tip, platform_anchor_2]
- [leg3_tip, platform_anchor_3]
- [leg4_tip, platform_anchor_4]
- [leg5_tip, platform_anchor_5]
- [leg6_tip, platform_anchor_6]
type: 3d
reading_range: [0.0, 0.18]
joint_limits_deg: {base: 40.0, platform: 40.0}
home_pose: [0.0, 0.0, 0.6, 0.0, 0.0, 0.0]
leg_diameter: 0.03
