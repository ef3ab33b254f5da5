# No recorded dataset: the run simulates a world (or replays `episode`).
name: none
