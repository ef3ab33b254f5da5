# Range outliers: 5 % of the observations get an extra N(0, 5 m) in range, N(0, 0.5 rad) in bearing.
defaults: [none]
outlier_share: 0.05
