"""The VSA-HD plant: two motors, the harmonic-drive differential with its two spring elements,
the link with its test mass and clamp fixture (`plant.VsaPlant`), its parameters (`params`),
the tabulated spring element it integrates with (`spring_table`) and the output encoder and
torque sensor it is read through (`sensors`).
"""
