# Run a hydrosweep spec as a Kubernetes Indexed Job: each pod (completion index) is one shard of
# the plan and writes its own part files into the shared volume.
#
#   kubectl create configmap hydrosweep-spec --from-file=spec.toml=sweeps/design_space.toml
#   kubectl apply -f sweeps/cluster/k8s-indexed-job.yaml
#   kubectl logs -l job-name=hydrosweep-design --prefix
#
# `completions` and `--shards` must be equal. JOB_COMPLETION_INDEX is set by Kubernetes for
# Indexed Jobs; `--shard auto --shards N` reads it as the shard index (an index >= N exits 2).
# A pod that fails or is killed is retried (backoffLimitPerIndex) with the same index and the
# same args, and `--resume` makes it finish its shard from its completed parts; the other pods
# are not disturbed (tests/cluster.rs: kubernetes_retried_pod_finishes_its_shard).
apiVersion: batch/v1
kind: Job
metadata:
  name: hydrosweep-design
spec:
  completionMode: Indexed
  completions: 8
  parallelism: 8
  backoffLimitPerIndex: 3
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: hydrosweep
          image: registry.example.org/hydrosweep:0.1.0   # an image with the hydrosweep binary
          command: ["hydrosweep"]
          args:
            - run
            - /spec/spec.toml
            - --out
            - /data/design
            - --resume
            - --shard
            - auto
            - --shards
            - "8"
            - --threads
            - "4"
          resources:
            requests: { cpu: "4", memory: 1Gi }
            limits: { cpu: "4", memory: 2Gi }
          volumeMounts:
            - { name: spec, mountPath: /spec, readOnly: true }
            - { name: data, mountPath: /data }
      volumes:
        - name: spec
          configMap: { name: hydrosweep-spec }
        - name: data
          persistentVolumeClaim: { claimName: hydrosweep-data }   # ReadWriteMany (NFS, CephFS, ...)
