# One-sided joint, posterior wall and bite plane, in the patient and in the inverse (issue 27):
#   jaw-lab run clench_release --config config/one_sided.yaml        (through the ROS graph, or --no-ros)
# The keys of config/run.yaml; everything not given is its default.
model:
  joint: unilateral             # the TMJ and the posterior wall push only (the forward step's active set)
  bite_planes_unilateral: true  # so does the bite plane
controller:
  unilateral_constraints: [RTMJ, RPOST, RBITE]   # the QP keeps them pushing or lets them open (solver daqp)
  solver: daqp
kernel: fused                   # the one-sided QP runs in the fused loop (the compiled kernel has the paper's QP only)
