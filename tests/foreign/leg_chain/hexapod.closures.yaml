closed_loop:
- [pied2_rotule, plateau_rotule_2]
- [pied3_rotule, plateau_rotule_3]
- [pied4_rotule, plateau_rotule_4]
- [pied5_rotule, plateau_rotule_5]
- [pied6_rotule, plateau_rotule_6]
type: 3d
name_mot: [pied1_verin, pied2_verin, pied3_verin, pied4_verin, pied5_verin, pied6_verin]
