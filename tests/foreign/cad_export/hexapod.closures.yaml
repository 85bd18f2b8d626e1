closed_loop:
- [Top_Plate_2, Top_Plate_closing_2]
- [Top_Plate_3, Top_Plate_closing_3]
- [Top_Plate_4, Top_Plate_closing_4]
- [Top_Plate_5, Top_Plate_closing_5]
- [Top_Plate_6, Top_Plate_closing_6]
type: [6d, 6d, 6d, 6d, 6d]
