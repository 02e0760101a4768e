# ingress-nginx's controller settings that ingress.yaml relies on (merge them into the
# controller's own ConfigMap): the maps of deploy/nginx/ivie.conf that define $ivie_route_key
# (tests/deploy/test_manifests.py checks they are the same text), and the header that hands a
# create its routing key. Depends on: ingress-nginx (namespace ingress-nginx), deploy/nginx/ivie.conf.
apiVersion: v1
kind: ConfigMap
metadata:
  name: ingress-nginx-controller
  namespace: ingress-nginx
data:
  proxy-set-headers: ingress-nginx/ivie-proxy-headers
  http-snippet: |
    map $http_x_ivie_session_key $ivie_client_key {
      "~^(?<ivie_ck>[0-9a-f]{24})$" $ivie_ck;
      default "";
    }
    map $request_id $ivie_request_key {
      "~^(?<ivie_rk>[0-9a-f]{24})" $ivie_rk;
      default $request_id;
    }
    map $ivie_client_key $ivie_create_key {
      "" $ivie_request_key;
      default $ivie_client_key;
    }
    map $uri $ivie_route_key {
      "~^/api/v1/sessions/[0-9a-f]{8}(?<ivie_sk>[0-9a-f]{24})(/.*)?$" $ivie_sk;
      default $ivie_create_key;
    }
---
apiVersion: v1
kind: ConfigMap
metadata:
  name: ivie-proxy-headers
  namespace: ingress-nginx
data:
  X-Ivie-Session-Key: $ivie_create_key
