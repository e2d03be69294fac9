# The merge step of k8s-scenarios-job.yaml: joins /data/shards into /data/merged
# (flights.jsonl in flight-index order, table.md, summary.md, heat maps). It fails, naming the
# indices, if a shard is missing or duplicated.
apiVersion: batch/v1
kind: Job
metadata:
  name: ccdrl-scenarios-merge
spec:
  backoffLimit: 0
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: merge
          image: ghcr.io/example/ccdrl:latest
          workingDir: /app
          command: ["ccdrl", "scenarios", "merge", "/data/shards", "--out", "/data/merged"]
          volumeMounts:
            - name: data
              mountPath: /data
      volumes:
        - name: data
          persistentVolumeClaim:
            claimName: ccdrl-scenarios
