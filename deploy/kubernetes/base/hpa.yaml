# More replicas when renders wait: the average of the pods' render queue depth, the gauge
# showroom_state{what="queue_depth"} of GET /metrics, through the custom metrics API. That needs
# prometheus-adapter with this rule (its config.yaml, "rules"):
#   - seriesQuery: 'showroom_state{what="queue_depth",namespace!="",pod!=""}'
#     resources: {overrides: {namespace: {resource: namespace}, pod: {resource: pod}}}
#     name: {as: showroom_queue_depth}
#     metricsQuery: 'max(showroom_state{what="queue_depth",<<.LabelMatchers>>}) by (<<.GroupBy>>)'
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: showroom
spec:
  scaleTargetRef:
    apiVersion: apps/v1
    kind: Deployment
    name: showroom
  minReplicas: 2
  maxReplicas: 8
  metrics:
    - type: Pods
      pods:
        metric:
          name: showroom_queue_depth
        target:
          type: AverageValue
          averageValue: "2"
  behavior:
    # A new replica starts cold (its scenes come from the shared folder and upload on first use):
    # scale down slowly.
    scaleDown:
      stabilizationWindowSeconds: 300
