# The causal module (erci/causal, DESIGN §4). Used by buffer=erci and buffer=perci.
# Stage 1, TICC (fast-ticc): window w, clusters K, sparsity lambda, switching cost beta.
# w=1 recovers mean-shift regimes (w=3 merged them in tests); beta sets the granularity:
# a few segments per episode keeps presence variables informative.
ticc_window: 1
ticc_clusters: 4
ticc_sparsity: 0.11
ticc_switch_cost: 2.0
ticc_max_iter: 100
# vectorised: fast-ticc's graphical-lasso ADMM with its per-element Z step vectorised and
# run in process (erci/causal/tscf/ticc_admm.py, same iterates); fast_ticc: the library's own.
ticc_admm: vectorised
# Stage 2, DTW k-means (tslearn): K' TSCFs; centroids fitted on at most dtw_max_fit
# segments (cost grows with segments), then every segment is assigned; optional band.
n_tscf: 6
dtw_max_iter: 10
dtw_max_fit: 200
dtw_radius: null
# numba: tslearn's DTW k-means algorithm on compiled, cached kernels (erci/causal/tscf/dtw.py);
# tslearn: tslearn's TimeSeriesKMeans itself (~60x slower; the committed Figure 4).
dtw_impl: numba
# GFCI: Fisher-z test level and BIC penalty discount.
alpha: 0.05
penalty_discount: 1.0
# Fewer episodes than this in a refresh: keep the previous weights.
min_episodes: 10
