# IVIE's HTTP API (CONTRACT.md "HTTP API (v1)" and docs/api.md) as OpenAPI 3.1, with the scene JSON
# as a JSON Schema (2020-12). Served by ivie-server at /api/v1/openapi.yaml; checked by
# tests/api/test_openapi.py against the running server and the documents' examples.
openapi: 3.1.0
jsonSchemaDialect: https://json-schema.org/draft/2020-12/schema
info:
  title: IVIE render server
  version: "1"
  summary: Interactive volume rendering of 3-D fluorescence microscopy over HTTP.
  description: |
    Stateless renders (`POST /api/v1/render`) for scripts, and sessions that hold a scene (view,
    transfer-function chain, colour maps) and answer frames at an interactive rate. Every error is
    JSON `{"error": {"code", "message", "field"}}`; `field` names the JSON field, query parameter,
    header or flag at fault. 4xx: the client's mistake; 5xx: the server's (503: try again later,
    or for `session_lost`: make the session again). Every answer carries `X-Ivie-Server`.

    Access (docs/security.md): a server on loopback without a token is open; one listening on
    any other address without `--token`/`--upload-token`/`--token-file` makes a random token and
    prints `http://HOST:PORT/?token=...` (`--no-auth` opts out). Then every `/api/` call needs a
    credential: `Authorization: Bearer TOKEN` (scripts) or the `ivie_auth` cookie that
    `GET /?token=TOKEN` sets (HttpOnly, SameSite=Strict, Secure with `--behind-tls`) while it
    redirects (303) to `/`. No or an unknown credential: 401 (`field`: `Authorization`, `Cookie`
    or, for `/?token=`, `token`). Viewer tokens (`--token`) render and explore; uploads need an
    editor token (`--upload-token`): 403 otherwise. A session answers only the credential that
    created it: any other gets 404, as for an id that does not exist.

    Statuses of the request itself, on any operation: 405 `method_not_allowed` for a method the
    path does not list (with `Allow`), 414 `uri_too_long` for a request line past the HTTP
    library's limit, 416 `bad_range` for a `Range` header that cannot be read (a readable one is
    ignored: answers are whole), 411 `length_required` for a chunked body. A scene body is JSON:
    `Content-Type: application/json` (or a `+json` type, none at all, or curl -d's default
    `application/x-www-form-urlencoded`); any other declared type, `text/plain` included, is 415
    `unsupported_media_type` on `Content-Type`.
  license:
    name: See the repository
servers:
  - url: http://127.0.0.1:8080
security:
  - {}
  - bearer: []
  - cookie: []
tags:
  - name: server
  - name: volumes
  - name: render
  - name: sessions

paths:
  /healthz:
    get:
      tags: [server]
      operationId: health
      summary: 200 when the server can render (never needs the token).
      security: [{}]
      responses:
        "200":
          description: The server is up.
          headers: {X-Ivie-Server: {$ref: "#/components/headers/X-Ivie-Server"}}
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Health"}
        "414": {$ref: "#/components/responses/UriTooLong"}
        "416": {$ref: "#/components/responses/BadRange"}
  /metrics:
    get:
      tags: [server]
      operationId: metrics
      summary: Prometheus text exposition 0.0.4 (frames, render times, sessions, memory, queue).
      security: [{}]
      responses:
        "200":
          description: Metrics.
          headers: {X-Ivie-Server: {$ref: "#/components/headers/X-Ivie-Server"}}
          content:
            text/plain:
              schema: {type: string}
        "414": {$ref: "#/components/responses/UriTooLong"}
        "416": {$ref: "#/components/responses/BadRange"}
  /api/v1/openapi.yaml:
    get:
      tags: [server]
      operationId: openapi
      summary: This document.
      responses:
        "200":
          description: The OpenAPI document.
          headers: {X-Ivie-Server: {$ref: "#/components/headers/X-Ivie-Server"}}
          content:
            application/yaml:
              schema: {type: string}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "414": {$ref: "#/components/responses/UriTooLong"}
        "416": {$ref: "#/components/responses/BadRange"}
  /api/v1/volumes:
    get:
      tags: [volumes]
      operationId: listVolumes
      summary: The volumes of the data root (`demo` first), with dims, spacing, type, channels.
      responses:
        "200":
          description: The listing.
          headers: {X-Ivie-Server: {$ref: "#/components/headers/X-Ivie-Server"}}
          content:
            application/json:
              schema:
                type: object
                required: [volumes]
                properties:
                  volumes:
                    type: array
                    items: {$ref: "#/components/schemas/VolumeInfo"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "414": {$ref: "#/components/responses/UriTooLong"}
        "416": {$ref: "#/components/responses/BadRange"}
    post:
      tags: [volumes]
      operationId: uploadVolume
      summary: Stores one volume file in DATA-ROOT/uploads/ (raw body with ?name=, or multipart).
      parameters:
        - name: name
          in: query
          description: The file's name (its last component is kept; an existing name gets a -2 suffix).
          schema: {type: string, maxLength: 200}
      requestBody:
        required: true
        content:
          application/octet-stream:
            schema: {type: string, contentMediaType: application/octet-stream}
          multipart/form-data:
            schema:
              type: object
              properties:
                file: {type: string, contentMediaType: application/octet-stream}
      responses:
        "201":
          description: Stored and loaded; its listing entry.
          headers: {X-Ivie-Server: {$ref: "#/components/headers/X-Ivie-Server"}}
          content:
            application/json:
              schema: {$ref: "#/components/schemas/VolumeInfo"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "411": {$ref: "#/components/responses/LengthRequired"}
        "413": {$ref: "#/components/responses/TooLarge"}
        "507": {$ref: "#/components/responses/OverMemoryBudget"}
        "414": {$ref: "#/components/responses/UriTooLong"}
        "416": {$ref: "#/components/responses/BadRange"}
  /api/v1/volumes/uploads/{name}:
    parameters:
      - name: name
        in: path
        required: true
        description: >-
          An upload's file name, as GET /api/v1/volumes lists it after uploads/; a path (/, \, ..)
          is refused, never trimmed.
        schema: {type: string, minLength: 1, maxLength: 200}
    delete:
      tags: [volumes]
      operationId: deleteUpload
      summary: >-
        Deletes an upload (editor credential, or an open server); sessions showing it keep their copy
        until they end.
      responses:
        "204":
          description: Deleted; no longer listed, and its bytes count against no quota.
          headers: {X-Ivie-Server: {$ref: "#/components/headers/X-Ivie-Server"}}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "404": {$ref: "#/components/responses/NotFound"}
        "414": {$ref: "#/components/responses/UriTooLong"}
        "416": {$ref: "#/components/responses/BadRange"}
  /api/v1/render:
    post:
      tags: [render]
      operationId: render
      summary: One frame of a scene, statelessly (for scripts).
      parameters:
        - $ref: "#/components/parameters/motion"
        - $ref: "#/components/parameters/format"
        - $ref: "#/components/parameters/quality"
        - $ref: "#/components/parameters/subsampling"
        - $ref: "#/components/parameters/upscale"
        - $ref: "#/components/parameters/t"
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: "#/components/schemas/Scene"}
      responses:
        "200": {$ref: "#/components/responses/Frame"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "404": {$ref: "#/components/responses/NotFound"}
        "413": {$ref: "#/components/responses/TooLarge"}
        "422": {$ref: "#/components/responses/Unsupported"}
        "503": {$ref: "#/components/responses/Unavailable"}
        "507": {$ref: "#/components/responses/OverMemoryBudget"}
        "411": {$ref: "#/components/responses/LengthRequired"}
        "414": {$ref: "#/components/responses/UriTooLong"}
        "415": {$ref: "#/components/responses/UnsupportedMediaType"}
        "416": {$ref: "#/components/responses/BadRange"}
  /api/v1/sessions:
    post:
      tags: [sessions]
      operationId: createSession
      summary: A session holding this scene (and its own settings).
      parameters:
        - name: X-Ivie-Session-Key
          in: header
          description: >-
            The routing key of the new session's id (24 lower-case hex digits), chosen by a
            balancer that hashes on it (docs/deploy.md); absent: a random key.
          schema: {type: string, pattern: "^[0-9a-f]{24}$"}
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: "#/components/schemas/ScenePatch"}
      responses:
        "201":
          description: Created.
          headers:
            Location:
              description: /api/v1/sessions/{id}
              schema: {type: string}
            X-Ivie-Server: {$ref: "#/components/headers/X-Ivie-Server"}
          content:
            application/json:
              schema: {$ref: "#/components/schemas/SessionVersion"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {$ref: "#/components/responses/Conflict"}
        "413": {$ref: "#/components/responses/TooLarge"}
        "422": {$ref: "#/components/responses/Unsupported"}
        "503": {$ref: "#/components/responses/Unavailable"}
        "507": {$ref: "#/components/responses/OverMemoryBudget"}
        "411": {$ref: "#/components/responses/LengthRequired"}
        "414": {$ref: "#/components/responses/UriTooLong"}
        "415": {$ref: "#/components/responses/UnsupportedMediaType"}
        "416": {$ref: "#/components/responses/BadRange"}
  /api/v1/sessions/{id}:
    parameters:
      - $ref: "#/components/parameters/id"
    get:
      tags: [sessions]
      operationId: getSession
      summary: The session's whole scene (re-POSTable) with its settings.
      responses:
        "200":
          description: The scene.
          headers:
            X-Ivie-Scene-Version: {$ref: "#/components/headers/X-Ivie-Scene-Version"}
            X-Ivie-Server: {$ref: "#/components/headers/X-Ivie-Server"}
          content:
            application/json:
              schema: {$ref: "#/components/schemas/FullScene"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "502": {$ref: "#/components/responses/SessionLost"}
        "503": {$ref: "#/components/responses/SessionLostOrUnavailable"}
        "414": {$ref: "#/components/responses/UriTooLong"}
        "416": {$ref: "#/components/responses/BadRange"}
    patch:
      tags: [sessions]
      operationId: patchSession
      summary: Merges part of a scene and/or settings, all or nothing; the version goes up by one.
      parameters:
        - $ref: "#/components/parameters/seq"
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: "#/components/schemas/ScenePatch"}
      responses:
        "200":
          description: Merged.
          headers: {X-Ivie-Server: {$ref: "#/components/headers/X-Ivie-Server"}}
          content:
            application/json:
              schema: {$ref: "#/components/schemas/SessionVersion"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "404": {$ref: "#/components/responses/NotFound"}
        "413": {$ref: "#/components/responses/TooLarge"}
        "422": {$ref: "#/components/responses/Unsupported"}
        "502": {$ref: "#/components/responses/SessionLost"}
        "503": {$ref: "#/components/responses/SessionLostOrUnavailable"}
        "507": {$ref: "#/components/responses/OverMemoryBudget"}
        "411": {$ref: "#/components/responses/LengthRequired"}
        "414": {$ref: "#/components/responses/UriTooLong"}
        "415": {$ref: "#/components/responses/UnsupportedMediaType"}
        "416": {$ref: "#/components/responses/BadRange"}
    delete:
      tags: [sessions]
      operationId: deleteSession
      summary: Ends the session.
      responses:
        "204":
          description: Ended.
          headers: {X-Ivie-Server: {$ref: "#/components/headers/X-Ivie-Server"}}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "502": {$ref: "#/components/responses/SessionLost"}
        "503": {$ref: "#/components/responses/SessionLostOrUnavailable"}
        "414": {$ref: "#/components/responses/UriTooLong"}
        "416": {$ref: "#/components/responses/BadRange"}
  /api/v1/sessions/{id}/frame:
    parameters:
      - $ref: "#/components/parameters/id"
    get:
      tags: [sessions]
      operationId: frame
      summary: The current scene's image; motion=1 meets the session's frame-time budget.
      parameters:
        - $ref: "#/components/parameters/motion"
        - $ref: "#/components/parameters/format"
        - $ref: "#/components/parameters/quality"
        - $ref: "#/components/parameters/subsampling"
        - $ref: "#/components/parameters/upscale"
        - $ref: "#/components/parameters/progressive"
        - $ref: "#/components/parameters/t"
        - name: If-None-Match
          in: header
          description: The ETag of a frame the client has; 304 when it is still current.
          schema: {type: string}
      responses:
        "200": {$ref: "#/components/responses/Frame"}
        "304":
          description: The frame the client has is current.
          headers:
            ETag: {$ref: "#/components/headers/ETag"}
            X-Ivie-Scene-Version: {$ref: "#/components/headers/X-Ivie-Scene-Version"}
            X-Ivie-Server: {$ref: "#/components/headers/X-Ivie-Server"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "422": {$ref: "#/components/responses/Unsupported"}
        "502": {$ref: "#/components/responses/SessionLost"}
        "503": {$ref: "#/components/responses/SessionLostOrUnavailable"}
        "414": {$ref: "#/components/responses/UriTooLong"}
        "416": {$ref: "#/components/responses/BadRange"}
    post:
      tags: [sessions]
      operationId: patchAndFrame
      summary: One round trip per motion frame; the body (optional) is merged as by PATCH, then the frame.
      parameters:
        - $ref: "#/components/parameters/seq"
        - $ref: "#/components/parameters/motion"
        - $ref: "#/components/parameters/format"
        - $ref: "#/components/parameters/quality"
        - $ref: "#/components/parameters/subsampling"
        - $ref: "#/components/parameters/upscale"
        - $ref: "#/components/parameters/progressive"
        - $ref: "#/components/parameters/t"
      requestBody:
        required: false
        content:
          application/json:
            schema: {$ref: "#/components/schemas/ScenePatch"}
      responses:
        "200": {$ref: "#/components/responses/Frame"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "404": {$ref: "#/components/responses/NotFound"}
        "413": {$ref: "#/components/responses/TooLarge"}
        "422": {$ref: "#/components/responses/Unsupported"}
        "502": {$ref: "#/components/responses/SessionLost"}
        "503": {$ref: "#/components/responses/SessionLostOrUnavailable"}
        "507": {$ref: "#/components/responses/OverMemoryBudget"}
        "411": {$ref: "#/components/responses/LengthRequired"}
        "414": {$ref: "#/components/responses/UriTooLong"}
        "415": {$ref: "#/components/responses/UnsupportedMediaType"}
        "416": {$ref: "#/components/responses/BadRange"}
  /api/v1/sessions/{id}/histogram:
    parameters:
      - $ref: "#/components/parameters/id"
    get:
      tags: [sessions]
      operationId: histogram
      summary: Histogram of the chain's output field.
      parameters:
        - name: bins
          in: query
          schema: {type: integer, minimum: 1, maximum: 65536, default: 256}
        - $ref: "#/components/parameters/channel"
      responses:
        "200":
          description: The histogram.
          headers: {X-Ivie-Server: {$ref: "#/components/headers/X-Ivie-Server"}}
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Histogram"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "502": {$ref: "#/components/responses/SessionLost"}
        "503": {$ref: "#/components/responses/SessionLostOrUnavailable"}
        "414": {$ref: "#/components/responses/UriTooLong"}
        "416": {$ref: "#/components/responses/BadRange"}
  /api/v1/sessions/{id}/boundary-histogram:
    parameters:
      - $ref: "#/components/parameters/id"
    get:
      tags: [sessions]
      operationId: boundaryHistogram
      summary: Histogram of boundary voxels of the chain's output and the iso-values found.
      parameters:
        - {name: threshold, in: query, description: "percentile 0..100 of |grad g| (default 0: the relative floor alone decides), or absolute (data units per unit length) with percentile=false", schema: {type: number, minimum: 0}}
        - {name: percentile, in: query, schema: {type: string, enum: ["true", "false", "1", "0"]}}
        - {name: bins, in: query, schema: {type: integer, minimum: 2, maximum: 65536}}
        - {name: smoothing, in: query, description: histogram Gaussian in bins, schema: {type: number, minimum: 0, maximum: 64}}
        - {name: sigma, in: query, description: "Gaussian pre-smoothing in voxels (= presmooth)", schema: {type: number, minimum: 0, maximum: 32}}
        - {name: presmooth, in: query, schema: {type: number, minimum: 0, maximum: 32}}
        - {name: min_prominence, in: query, schema: {type: number, minimum: 0, maximum: 1}}
        - {name: relative, in: query, schema: {type: number, minimum: 0, maximum: 1}}
        - {name: thin, in: query, schema: {type: string, enum: ["true", "false", "1", "0"]}}
        - {name: scales, in: query, description: "up to 8 comma-separated pre-smoothing sigmas, 0..32 (multiscale)", schema: {type: string}}
        - $ref: "#/components/parameters/channel"
      responses:
        "200":
          description: The boundary histogram.
          headers: {X-Ivie-Server: {$ref: "#/components/headers/X-Ivie-Server"}}
          content:
            application/json:
              schema: {$ref: "#/components/schemas/BoundaryAnswer"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "502": {$ref: "#/components/responses/SessionLost"}
        "503": {$ref: "#/components/responses/SessionLostOrUnavailable"}
        "414": {$ref: "#/components/responses/UriTooLong"}
        "416": {$ref: "#/components/responses/BadRange"}
  /api/v1/sessions/{id}/slice:
    parameters:
      - $ref: "#/components/parameters/id"
    get:
      tags: [sessions]
      operationId: slice
      summary: A voxel plane of the chain output, classified by the colour map(s), nearest-neighbour.
      parameters:
        - {name: axis, in: query, required: true, schema: {type: string, enum: [x, y, z]}}
        - {name: index, in: query, required: true, description: "voxel plane 0..n-1 along axis", schema: {type: integer, minimum: 0}}
        - {name: format, in: query, schema: {type: string, enum: [png, jpeg], default: png}}
        - {name: width, in: query, schema: {type: integer, minimum: 1, maximum: 4096}}
        - {name: height, in: query, schema: {type: integer, minimum: 1, maximum: 4096}}
      responses:
        "200":
          description: The slice image.
          headers:
            X-Ivie-Scene-Version: {$ref: "#/components/headers/X-Ivie-Scene-Version"}
            X-Ivie-Server: {$ref: "#/components/headers/X-Ivie-Server"}
          content:
            image/png: {schema: {type: string, contentMediaType: image/png}}
            image/jpeg: {schema: {type: string, contentMediaType: image/jpeg}}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "502": {$ref: "#/components/responses/SessionLost"}
        "503": {$ref: "#/components/responses/SessionLostOrUnavailable"}
        "414": {$ref: "#/components/responses/UriTooLong"}
        "416": {$ref: "#/components/responses/BadRange"}

components:
  securitySchemes:
    bearer:
      type: http
      scheme: bearer
      description: >-
        A viewer (--token) or editor (--upload-token) token; needed on every /api/ call of a
        server with tokens (one off loopback always has one unless --no-auth).
    cookie:
      type: apiKey
      in: cookie
      name: ivie_auth
      description: >-
        The browser's session cookie, set by GET /?token=TOKEN (a 303 to /; HttpOnly,
        SameSite=Strict, Max-Age --cookie-ttl, Secure with --behind-tls). It stands for the
        token's identity and role until it expires or the server restarts.

  parameters:
    id:
      name: id
      in: path
      required: true
      description: "32 lower-case hex digits: the owner's 8-digit tag, then the 24-digit routing key (docs/deploy.md)."
      schema: {$ref: "#/components/schemas/SessionId"}
    channel:
      name: channel
      in: query
      description: "Entry N of the scene's channels (its own chain's output); default 0."
      schema: {type: integer, minimum: 0, maximum: 1023, default: 0}
    seq:
      name: X-Ivie-Seq
      in: header
      description: "The patch's number (1, 2, ... per client): a top-level section that a patch with a higher number has already set is left as that patch set it, so requests that overtake each other on the way cannot undo a newer change."
      schema: {type: integer, minimum: 1, maximum: 9007199254740992}
    motion:
      name: motion
      in: query
      description: "1: a motion frame within the session's motion_budget_ms; 0: full quality."
      schema: {type: integer, enum: [0, 1], default: 0}
    format:
      name: format
      in: query
      description: Overrides the scene's image.format.
      schema: {type: string, enum: [jpeg, png]}
    quality:
      name: quality
      in: query
      description: Overrides the scene's image.quality (JPEG).
      schema: {type: integer, minimum: 1, maximum: 100}
    subsampling:
      name: subsampling
      in: query
      description: Overrides the scene's image.subsampling (JPEG chroma).
      schema: {type: string, enum: ["444", "422", "420", gray]}
    upscale:
      name: upscale
      in: query
      description: >-
        0: a motion frame comes at its render size (X-Ivie-Scale times the requested one, rounded)
        for the client to scale up, and its cost model counts that size's encode; 1 (default): scaled
        up to the requested size. Stills are at the requested size either way.
      schema: {type: integer, enum: [0, 1], default: 1}
    progressive:
      name: progressive
      in: query
      description: >-
        1 (stills): a still that will take longer than about a frame (twice the session's
        motion_budget_ms; a session's first still is taken to be so) is answered at once by a
        motion frame of the view at full size with X-Ivie-Refining 1, while the still itself renders
        in the background; the next request of that still (without progressive) joins that render.
        0 (default): the still is answered when it is drawn.
      schema: {type: integer, enum: [0, 1], default: 0}
    t:
      name: t
      in: query
      description: Ignored (a cache-buster).
      schema: {type: string}

  headers:
    X-Ivie-Server:
      description: The server instance that answered (--instance-id; default <hostname>-<pid>).
      schema: {type: string}
    X-Ivie-Scene-Version:
      description: The scene version the answer shows.
      schema: {type: integer, minimum: 1}
    ETag:
      description: Hash of the frame's cache key (scene, volume, motion quality and upscale, format, quality, subsampling).
      schema: {type: string}
    Retry-After:
      description: Seconds to wait before trying again.
      schema: {type: integer}
    Allow:
      description: The methods this path answers.
      schema: {type: string}

  responses:
    Frame:
      description: The image.
      headers:
        ETag: {$ref: "#/components/headers/ETag"}
        Cache-Control: {description: no-cache, schema: {type: string}}
        X-Ivie-Scene-Version: {$ref: "#/components/headers/X-Ivie-Scene-Version"}
        X-Ivie-Slices: {description: slices the renderer drew, schema: {type: integer}}
        X-Ivie-Estimated-Db: {description: "stills: the PSNR against the reference the renderer estimated", schema: {type: number}}
        X-Ivie-Scale: {description: render resolution / requested, schema: {type: number}}
        X-Ivie-Render-Ms: {description: "draw time, readback included", schema: {type: number}}
        X-Ivie-Readback-Ms: {schema: {type: number}}
        X-Ivie-Encode-Ms: {description: "encode time, scale-up included", schema: {type: number}}
        X-Ivie-Chain-Ms: {description: chain evaluation this frame spent (0 when cached), schema: {type: number}}
        X-Ivie-Partial: {description: "1: a slice-based motion frame", schema: {type: integer, enum: [0, 1]}}
        X-Ivie-Method: {description: the method that drew the frame, schema: {type: string}}
        X-Ivie-Motion: {schema: {type: integer, enum: [0, 1]}}
        X-Ivie-Frame-Source: {description: "progressive: a progressive still's fast frame; refined: the still a progressive request started", schema: {type: string, enum: [render, cache, progressive, refined]}}
        X-Ivie-Level: {description: "volumes with a pyramid (OME-Zarr): the level drawn, 0 the finest", schema: {type: integer, minimum: 0}}
        X-Ivie-Refining: {description: "1: a fast frame of the view asked for; its refined still renders, ask for it again (progressive=1)", schema: {type: integer, enum: [1]}}
        X-Ivie-Server: {$ref: "#/components/headers/X-Ivie-Server"}
      content:
        image/jpeg: {schema: {type: string, contentMediaType: image/jpeg}}
        image/png: {schema: {type: string, contentMediaType: image/png}}
    BadRequest:
      description: "invalid_field, bad_json, bad_query, bad_file, bad_request: the field is named."
      content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}
    Unauthorized:
      description: "unauthorized: the server has tokens and the request has none (field Authorization), a wrong one (Authorization) or an unknown or expired cookie (Cookie; the answer clears it)."
      headers:
        WWW-Authenticate: {schema: {type: string, const: Bearer}}
      content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}
    Forbidden:
      description: "forbidden: a volume path outside the data root; uploads turned off; an upload with a viewer token (field Authorization)."
      content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}
    NotFound:
      description: "not_found: no such route, session (ended, expired or made with another credential) or volume."
      content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}
    MethodNotAllowed:
      description: "method_not_allowed: a known path, another method."
      headers: {Allow: {$ref: "#/components/headers/Allow"}}
      content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}
    UriTooLong:
      description: "uri_too_long: the request line is longer than the HTTP library reads."
      content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}
    BadRange:
      description: "bad_range: a Range header that cannot be read (a readable one is ignored)."
      content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}
    UnsupportedMediaType:
      description: "unsupported_media_type: a body declared as another type than JSON (text/plain, ...)."
      content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}
    Conflict:
      description: "session_exists: the X-Ivie-Session-Key is in use on this server."
      content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}
    LengthRequired:
      description: "length_required: a chunked body."
      content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}
    TooLarge:
      description: "too_large: a body over --max-body (1 MiB), an upload over the quota left."
      content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}
    Unsupported:
      description: "unsupported, no_gl: a method this server or thread cannot run."
      content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}
    Unavailable:
      description: "too_many_sessions, unavailable: --max-sessions reached, shutting down, no server reachable."
      headers: {Retry-After: {$ref: "#/components/headers/Retry-After"}}
      content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}
    SessionLost:
      description: "session_lost (from a balancer): no server holding the session can be reached; make it again."
      content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}
    SessionLostOrUnavailable:
      description: "session_lost (a server started with --behind-balancer): the session's owner process is gone (make it again from its scene); unavailable: shutting down."
      content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}
    OverMemoryBudget:
      description: "over_memory_budget: the volume does not fit in --memory-budget."
      content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}

  schemas:
    Error:
      type: object
      required: [error]
      additionalProperties: false
      properties:
        error:
          type: object
          required: [code, message, field]
          additionalProperties: false
          properties:
            code:
              type: string
              description: A stable machine-readable word.
              examples: [invalid_field, bad_json, bad_query, bad_file, bad_request, unauthorized,
                         forbidden, not_found, method_not_allowed, session_exists, length_required,
                         too_large, uri_too_long, unsupported, no_gl, too_many_sessions,
                         unavailable, session_lost, over_memory_budget, internal]
            message: {type: string}
            field: {type: string, description: "The field, query parameter, header or flag at fault; empty when none."}

    SessionId:
      type: string
      pattern: "^[0-9a-f]{32}$"

    SessionVersion:
      type: object
      required: [id, version]
      properties:
        id: {$ref: "#/components/schemas/SessionId"}
        version: {type: integer, minimum: 1}

    Health:
      type: object
      required: [status, gl_renderer, render_threads, methods, sessions]
      properties:
        status: {const: ok}
        instance: {type: string, description: the X-Ivie-Server value}
        gl_renderer: {type: string}
        render_threads: {type: integer, minimum: 1}
        methods: {type: array, items: {$ref: "#/components/schemas/Method"}}
        sessions: {type: integer, minimum: 0}
        memory: {type: object, description: "budget, process_resident, allocator (malloc's in_use, free, heap, mapped) and the MemoryPlan parts (bytes)"}
        auto:
          type: object
          description: >-
            render.method "auto": its calibration, measured beside the server at start; until it
            is ready, auto frames are drawn by the provisional choice.
          required: [state]
          properties:
            state: {enum: [idle, measuring, ready, failed]}
            still: {type: object, properties: {method: {type: string}, slice_factor: {type: number}}}
            motion: {type: object, properties: {method: {type: string}, slice_factor: {type: number}}}
            machine: {type: string}
            from_cache: {type: boolean}
            error: {type: string}

    VolumeInfo:
      type: object
      required: [name, dims, spacing, type, channels]
      properties:
        name: {type: string}
        dims: {$ref: "#/components/schemas/IntVec3"}
        spacing: {$ref: "#/components/schemas/Vec3"}
        type: {type: string, examples: [uint8, uint16, float32]}
        channels: {type: integer, minimum: 1}
        times: {type: integer, minimum: 1}
        unit: {type: string}
        format: {type: string}
        file_type: {type: string}
        notes: {type: array, items: {type: string}}
        bytes: {type: integer, minimum: 0}
        channel_colors: {type: array, items: {$ref: "#/components/schemas/Color"}}
        levels:
          description: "the pyramid's levels, finest first (an OME-Zarr store's multiscales; one for a plain file): each level's dims and its own voxel spacing"
          type: array
          minItems: 1
          items:
            type: object
            required: [dims, spacing]
            properties:
              dims: {$ref: "#/components/schemas/IntVec3"}
              spacing: {$ref: "#/components/schemas/Vec3"}

    Histogram:
      type: object
      required: [bins, lo, hi, range, counts, version]
      properties:
        bins: {type: integer, minimum: 1}
        lo: {type: number}
        hi: {type: number}
        range: {type: array, items: {type: number}, minItems: 2, maxItems: 2}
        counts: {type: array, items: {type: integer, minimum: 0}}
        stage_ms: {type: array, items: {type: ["number", "null"]}}
        chain_ms: {type: number}
        version: {type: integer, minimum: 1}
        nonfinite:
          description: float samples in no bin (lo and hi are the finite range)
          type: object
          properties:
            nan: {type: integer, minimum: 0}
            pos_inf: {type: integer, minimum: 0}
            neg_inf: {type: integer, minimum: 0}

    BoundaryHistogram:
      type: object
      required: [lo, hi, bins, counts, iso_values]
      properties:
        lo: {type: number}
        hi: {type: number}
        bins: {type: integer}
        presmooth: {type: number}
        threshold: {type: number}
        boundary_voxels: {type: integer, minimum: 0}
        counts: {type: array, items: {type: number}}
        smoothed: {type: array, items: {type: number}}
        mean_gradient: {type: array, items: {type: number}}
        iso_values:
          type: array
          items:
            type: object
            required: [value]
            properties:
              value: {type: number}
              prominence: {type: number}
              height: {type: number}
              mean_gradient: {type: number}
              score: {type: number}
    BoundaryAnswer:
      allOf:
        - $ref: "#/components/schemas/BoundaryHistogram"
        - type: object
          required: [version]
          properties:
            version: {type: integer, minimum: 1}
            options: {type: object}
            scales: {type: array, items: {$ref: "#/components/schemas/BoundaryHistogram"}}

    # ---- The scene (CONTRACT.md "Scene JSON" and "Microscopy scene fields") ----------------
    Number: {type: number, minimum: -1.0e+30, maximum: 1.0e+30}
    Vec3:
      type: array
      items: {$ref: "#/components/schemas/Number"}
      minItems: 3
      maxItems: 3
    IntVec3:
      type: array
      items: {type: integer, minimum: 1}
      minItems: 3
      maxItems: 3
    Unit: {type: number, minimum: 0, maximum: 1}
    Color:
      type: array
      items: {$ref: "#/components/schemas/Unit"}
      minItems: 3
      maxItems: 3
    Method:
      type: string
      enum: [slices2d, reference, shearwarp, raycast, slices3d, auto]
    Colormap:
      description: "Control points [value, r, g, b, a], value non-decreasing, in data units; piecewise linear, clamped outside."
      type: array
      minItems: 1
      items:
        type: array
        prefixItems:
          - $ref: "#/components/schemas/Number"
          - $ref: "#/components/schemas/Unit"
          - $ref: "#/components/schemas/Unit"
          - $ref: "#/components/schemas/Unit"
          - $ref: "#/components/schemas/Unit"
        minItems: 5
        maxItems: 5

    Scene:
      description: >-
        A render's whole description; the stateless render endpoint and sessions accept any
        subset of its keys (the rest take their defaults, or, for a PATCH, stay as they were).
      type: object
      additionalProperties: false
      properties:
        volume: {$ref: "#/components/schemas/SceneVolume"}
        camera: {$ref: "#/components/schemas/Camera"}
        transfer: {$ref: "#/components/schemas/Transfer"}
        channels:
          description: "Replaces volume.channel and transfer when present; at most 16."
          type: array
          maxItems: 16
          items: {$ref: "#/components/schemas/ChannelSpec"}
        render: {$ref: "#/components/schemas/Render"}
        clip: {$ref: "#/components/schemas/Clip"}
        image: {$ref: "#/components/schemas/Image"}
    ScenePatch:
      description: A scene (or part of one) with the session's own settings.
      type: object
      additionalProperties: false
      properties:
        volume: {$ref: "#/components/schemas/SceneVolume"}
        camera: {$ref: "#/components/schemas/Camera"}
        transfer: {$ref: "#/components/schemas/Transfer"}
        channels: {$ref: "#/components/schemas/Scene/properties/channels"}
        render: {$ref: "#/components/schemas/Render"}
        clip: {$ref: "#/components/schemas/Clip"}
        image: {$ref: "#/components/schemas/Image"}
        session: {$ref: "#/components/schemas/SessionSettings"}
    FullScene:
      description: What GET /api/v1/sessions/{id} answers (every key present); re-POSTable.
      allOf:
        - $ref: "#/components/schemas/ScenePatch"
        - required: [volume, camera, transfer, render, image, channels, clip, session]
    SessionSettings:
      type: object
      additionalProperties: false
      properties:
        motion_budget_ms:
          description: The frame-time budget of motion=1 frames.
          type: number
          minimum: 1
          maximum: 10000
          default: 33

    SceneVolume:
      type: object
      additionalProperties: false
      properties:
        path: {type: string, description: "A name in the data root (as /api/v1/volumes lists it) or demo."}
        channel: {type: integer, minimum: 0, maximum: 1023, default: 0}
        time: {type: integer, minimum: 0, maximum: 1000000, default: 0, description: the time point of a 4-D/5-D stack}
        spacing:
          description: >-
            The voxel size [sx, sy, sz] to use instead of the one the file stores (or lacks); the
            world box follows it. null: the file's again. Another path drops it unless given again.
          type: [array, "null"]
          items: {type: number, exclusiveMinimum: 0, maximum: 1.0e+30}
          minItems: 3
          maxItems: 3

    Camera:
      description: >-
        Orbit shorthand (azimuth_deg, elevation_deg, zoom: VTK's ResetCamera, Azimuth, Elevation,
        Zoom) or an explicit camera (eye, center and up), not both.
      type: object
      additionalProperties: false
      properties:
        azimuth_deg: {type: number, minimum: -1000000, maximum: 1000000}
        elevation_deg: {type: number, minimum: -90, maximum: 90}
        zoom: {type: number, exclusiveMinimum: 0.001, maximum: 10000}
        projection: {type: string, enum: [perspective, orthographic], default: perspective}
        eye: {$ref: "#/components/schemas/Vec3"}
        center: {$ref: "#/components/schemas/Vec3"}
        up: {$ref: "#/components/schemas/Vec3"}
        fov_y_deg: {type: number, exclusiveMinimum: 0, maximum: 179}
        parallel_scale: {type: number, exclusiveMinimum: 0, description: half the view height in world units}
      not:
        anyOf:
          - required: [eye, azimuth_deg]
          - required: [eye, elevation_deg]
          - required: [eye, zoom]
          - required: [center, azimuth_deg]
          - required: [center, elevation_deg]
          - required: [center, zoom]
          - required: [up, azimuth_deg]
          - required: [up, elevation_deg]
          - required: [up, zoom]

    Transfer:
      type: object
      additionalProperties: false
      properties:
        chain: {$ref: "#/components/schemas/Chain"}
        colormap: {$ref: "#/components/schemas/Colormap"}

    ChannelSpec:
      type: object
      additionalProperties: false
      properties:
        channel: {type: integer, minimum: 0, maximum: 1023}
        colormap: {$ref: "#/components/schemas/Colormap"}
        chain: {$ref: "#/components/schemas/Chain"}
        visible: {type: boolean, default: true}

    Render:
      type: object
      additionalProperties: false
      properties:
        method: {$ref: "#/components/schemas/Method"}
        slices: {type: integer, minimum: 0, maximum: 16384, description: "0: the least work meeting target_db (stills)"}
        target_db:
          description: >-
            A still at slices 0 keeps at least this PSNR against the reference with the least work
            the method finds for the scene (checked by reference rays at the frame's pixels;
            X-Ivie-Estimated-Db); see docs/target.md.
          type: number
          minimum: 20
          maximum: 80
          default: 40
        step: {type: number, minimum: 0, maximum: 64}
        mode:
          type: string
          enum: [composite, mip, iso, boundary, minip, average, isosurface]
          default: composite
        classification:
          description: >-
            composite mode: "preintegrated" classifies each ray segment between two samples
            whole, its value linear along it (Engel, Kraus & Ertl 2001); "post" classifies the
            samples alone. Absent: the method's own default (shearwarp pre-integrates;
            raycast and slices2d on request; slices3d not yet), see docs/sample.md.
          type: string
          enum: [preintegrated, post]
        background: {$ref: "#/components/schemas/Color"}
        iso:
          description: "isosurface mode: a list of surfaces; iso mode: a band {values, width}."
          oneOf:
            - type: array
              maxItems: 16
              items:
                type: object
                additionalProperties: false
                required: [value]
                properties:
                  value: {$ref: "#/components/schemas/Number"}
                  color: {$ref: "#/components/schemas/Color"}
                  opacity: {$ref: "#/components/schemas/Unit"}
            - type: object
              additionalProperties: false
              properties:
                values: {type: array, maxItems: 64, items: {type: number}}
                width: {type: number, minimum: 0}
        boundary:
          type: object
          additionalProperties: false
          properties:
            threshold: {type: number, minimum: 0}
            scale: {type: number, minimum: 0}
        shading:
          description: "Blinn-Phong with a headlight; absent or null: no shading."
          oneOf:
            - type: "null"
            - type: object
              additionalProperties: false
              properties:
                ambient: {$ref: "#/components/schemas/Unit"}
                diffuse: {$ref: "#/components/schemas/Unit"}
                specular: {$ref: "#/components/schemas/Unit"}
                shininess: {type: number, minimum: 0, maximum: 1000}

    Clip:
      type: object
      additionalProperties: false
      properties:
        box:
          description: "[[xmin, ymin, zmin], [xmax, ymax, zmax]] in world units; null removes it."
          oneOf:
            - type: "null"
            - type: array
              items: {$ref: "#/components/schemas/Vec3"}
              minItems: 2
              maxItems: 2
        planes:
          description: "[a, b, c, d]: only points with a x + b y + c z + d >= 0 are rendered."
          type: array
          maxItems: 32
          items:
            type: array
            items: {$ref: "#/components/schemas/Number"}
            minItems: 4
            maxItems: 4

    Image:
      type: object
      additionalProperties: false
      properties:
        width: {type: integer, minimum: 1, maximum: 4096, default: 512}
        height: {type: integer, minimum: 1, maximum: 4096, default: 512}
        format: {type: string, enum: [jpeg, png], default: jpeg}
        quality: {type: integer, minimum: 1, maximum: 100, default: 90}
        subsampling: {type: string, enum: ["444", "422", "420", gray]}
        scale_bar: {type: boolean, default: false}
        axes: {type: boolean, default: false}
        box: {type: boolean, default: false, description: "IVIE extension: the volume box's edges"}

    # ---- Transfer-function chains (CONTRACT.md "Operators of a chain") --------------------
    Chain:
      type: array
      maxItems: 64
      items: {$ref: "#/components/schemas/Stage"}
    Size:
      description: An odd window width m (an m x m x m window).
      type: integer
      minimum: 1
      maximum: 15
      not: {multipleOf: 2}
    Sigma:
      description: "In voxels (or physical units with units: physical), each 0..32, not all zero."
      oneOf:
        - {type: number, exclusiveMinimum: 0, maximum: 32}
        - type: array
          items: {type: number, minimum: 0, maximum: 32}
          minItems: 3
          maxItems: 3
          contains: {exclusiveMinimum: 0}
    Units: {type: string, enum: [voxels, physical], default: voxels}
    Stage:
      type: object
      required: [op]
      properties:
        op:
          type: string
          enum: [intensity_table, window, gamma, equalize, convolve, mean, gaussian, median,
                 laplacian, sharpen, unsharp, gradient_magnitude, gradient_threshold, dilate,
                 erode, diffusion, bleach_correction]
        enabled: {type: boolean, default: true}
      allOf:
        - if: {properties: {op: {const: intensity_table}}}
          then:
            required: [points]
            properties:
              op: true
              enabled: true
              points:
                type: array
                minItems: 2
                maxItems: 4096
                items: {type: array, items: {$ref: "#/components/schemas/Number"}, minItems: 2, maxItems: 2}
            additionalProperties: false
        - if: {properties: {op: {const: window}}}
          then:
            required: [center, width]
            properties: {op: true, enabled: true, center: {$ref: "#/components/schemas/Number"}, width: {type: number, exclusiveMinimum: 0}}
            additionalProperties: false
        - if: {properties: {op: {const: gamma}}}
          then:
            required: [gamma]
            properties: {op: true, enabled: true, gamma: {type: number, exclusiveMinimum: 0, maximum: 100}}
            additionalProperties: false
        - if: {properties: {op: {const: equalize}}}
          then:
            properties: {op: true, enabled: true, bins: {type: integer, minimum: 2, maximum: 65536, default: 256}}
            additionalProperties: false
        - if: {properties: {op: {const: convolve}}}
          then:
            required: [size, mask]
            properties: {op: true, enabled: true, size: {$ref: "#/components/schemas/Size"}, mask: {type: array, items: {type: number}, description: "size^3 numbers, x fastest"}}
            additionalProperties: false
        - if: {properties: {op: {enum: [mean, dilate, erode]}}}
          then:
            required: [size]
            properties: {op: true, enabled: true, size: {$ref: "#/components/schemas/Size"}}
            additionalProperties: false
        - if: {properties: {op: {const: gaussian}}}
          then:
            required: [sigma]
            properties: {op: true, enabled: true, sigma: {$ref: "#/components/schemas/Sigma"}, units: {$ref: "#/components/schemas/Units"}}
            additionalProperties: false
        - if: {properties: {op: {const: median}}}
          then:
            required: [size]
            properties: {op: true, enabled: true, size: {type: integer, enum: [3, 5, 7]}}
            additionalProperties: false
        - if: {properties: {op: {const: unsharp}}}
          then:
            required: [gamma, sigma]
            properties: {op: true, enabled: true, gamma: {type: number, minimum: 0, maximum: 100}, sigma: {$ref: "#/components/schemas/Sigma"}, units: {$ref: "#/components/schemas/Units"}}
            additionalProperties: false
        - if: {properties: {op: {const: gradient_threshold}}}
          then:
            required: [threshold]
            properties: {op: true, enabled: true, threshold: {type: number, minimum: 0}}
            additionalProperties: false
        - if: {properties: {op: {const: diffusion}}}
          then:
            required: [kappa, iterations, step]
            properties: {op: true, enabled: true, kappa: {type: number, exclusiveMinimum: 0}, iterations: {type: integer, minimum: 1, maximum: 200}, step: {type: number, exclusiveMinimum: 0, maximum: 0.16666666666666666}}
            additionalProperties: false
        - if: {properties: {op: {enum: [laplacian, sharpen, gradient_magnitude, bleach_correction]}}}
          then:
            properties: {op: true, enabled: true}
            additionalProperties: false
