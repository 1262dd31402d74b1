openapi: 3.0.3
info:
  title: Meniscus simulation service
  version: 0.1.0
  description: |
    Jobs that run the Meniscus FPM engine on a scene, with live streaming over a WebSocket.
    Every error answers with a JSON body `{"error": "...", "field": "..."}` (`field` only on 422).
    When the server has a token (`MENISCUS_TOKEN`), every `/api/v1` route needs
    `Authorization: Bearer TOKEN` (the stream also accepts `?token=TOKEN`, which browsers can send);
    `/`, `/web/*`, `/healthz` and `/metrics` stay open. The binary frame layout is in `api/frames.md`.
servers:
  - url: http://127.0.0.1:8080
security:
  - bearer: []
paths:
  /:
    get:
      summary: The web page.
      security: []
      responses:
        "200":
          description: HTML page.
          content:
            text/html: {}
  /web/{file}:
    get:
      summary: A static asset of the page (app.js, style.css, uPlot.iife.min.js, uPlot.min.css, uPlot.LICENSE).
      security: []
      parameters:
        - name: file
          in: path
          required: true
          schema: {type: string}
      responses:
        "200":
          description: The file.
        "404":
          $ref: "#/components/responses/NotFound"
  /healthz:
    get:
      summary: Liveness.
      security: []
      responses:
        "200":
          description: Alive.
          content:
            application/json:
              schema:
                type: object
                properties:
                  status: {type: string, enum: [ok]}
                  version: {type: string}
                  workers: {type: integer}
  /metrics:
    get:
      summary: Prometheus metrics.
      description: |
        `meniscus_jobs{status=...}`, `meniscus_queue_length`, `meniscus_workers`,
        `meniscus_steps_per_second`, `meniscus_steps_total`, `meniscus_socket_clients`,
        `meniscus_frames_sent_total`, `meniscus_frames_dropped_total`, `meniscus_stream_catchups_total`,
        `meniscus_jobs_submitted_total`.
      security: []
      responses:
        "200":
          description: Prometheus text exposition format 0.0.4.
          content:
            text/plain: {}
  /api/v1/presets:
    get:
      summary: The built-in scenes and their parameters (defaults and ranges).
      responses:
        "200":
          description: Presets.
          content:
            application/json:
              schema:
                type: object
                properties:
                  presets:
                    type: array
                    items: {$ref: "#/components/schemas/Preset"}
        "401":
          $ref: "#/components/responses/Unauthorized"
  /api/v1/report:
    get:
      summary: The latest validation report.
      description: |
        `report.json` of the report directory (`MENISCUS_REPORT_DIR`, default `DATA_DIR/report`),
        as written by `meniscus validate --out DIR`: per case and resolution the parameters,
        particles, steps, wall and CPU seconds, status (with the reason of a run that diverged),
        every error and exact value, the case's metrics with target and met, the measured orders,
        and the list of plots (`plots[].file`, served by `/api/v1/report/{file}`). Peer codes'
        cases carry their `code` name. 404 when no report has been written.
      responses:
        "200":
          description: The report as stored.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Report"}
        "401":
          $ref: "#/components/responses/Unauthorized"
        "404":
          $ref: "#/components/responses/NotFound"
  /api/v1/report/{file}:
    get:
      summary: One plot of the validation report (an SVG named in `plots[].file`).
      parameters:
        - name: file
          in: path
          required: true
          description: Plot file name, `NAME.svg` (letters, digits, `_`, `-`, `.`); anything else is a 404.
          schema: {type: string, pattern: "^[A-Za-z0-9_][A-Za-z0-9_.-]*\\.svg$"}
      responses:
        "200":
          description: The plot.
          content:
            image/svg+xml: {}
        "401":
          $ref: "#/components/responses/Unauthorized"
        "404":
          $ref: "#/components/responses/NotFound"
  /api/v1/jobs:
    post:
      summary: Submit a job.
      description: |
        The body is a scene (the engine's scene JSON, see the engine's scene format) or
        `{"preset": NAME, "params": {NAME: number, "dotted.scene.path": value}}`.
        The scene is validated against the server's limits (particles, outputs) before it is queued.
      requestBody:
        required: true
        content:
          application/json:
            schema:
              oneOf:
                - {$ref: "#/components/schemas/Scene"}
                - {$ref: "#/components/schemas/PresetRequest"}
      responses:
        "201":
          description: Queued.
          headers:
            Location:
              schema: {type: string}
          content:
            application/json:
              schema:
                type: object
                required: [id, status]
                properties:
                  id: {type: string}
                  status: {type: string, enum: [queued]}
                  url: {type: string}
                  stream: {type: string}
        "400":
          $ref: "#/components/responses/BadRequest"
        "401":
          $ref: "#/components/responses/Unauthorized"
        "413":
          description: Body larger than the configured limit.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Error"}
        "415":
          description: The content type is not application/json.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Error"}
        "422":
          description: Invalid scene; `field` is the JSON path of the offending field.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Error"}
        "429":
          description: The queue is full.
          headers:
            Retry-After:
              schema: {type: integer}
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Error"}
    get:
      summary: Jobs, newest first.
      parameters:
        - {name: limit, in: query, schema: {type: integer, minimum: 1, maximum: 100, default: 20}}
        - {name: offset, in: query, schema: {type: integer, minimum: 0, default: 0}}
      responses:
        "200":
          description: A page of jobs (without scene and summary).
          content:
            application/json:
              schema:
                type: object
                properties:
                  jobs:
                    type: array
                    items: {$ref: "#/components/schemas/Job"}
                  total: {type: integer}
                  limit: {type: integer}
                  offset: {type: integer}
        "400":
          $ref: "#/components/responses/BadRequest"
        "401":
          $ref: "#/components/responses/Unauthorized"
  /api/v1/jobs/{id}:
    parameters:
      - $ref: "#/components/parameters/Id"
    get:
      summary: One job, with its scene and, once finished, the run summary.
      responses:
        "200":
          description: The job.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Job"}
        "401":
          $ref: "#/components/responses/Unauthorized"
        "404":
          $ref: "#/components/responses/NotFound"
    delete:
      summary: Cancel a queued or running job.
      responses:
        "200":
          description: A queued job, now cancelled.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Job"}
        "202":
          description: A running job; it stops within one step.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Job"}
        "401":
          $ref: "#/components/responses/Unauthorized"
        "404":
          $ref: "#/components/responses/NotFound"
        "409":
          description: The job is already finished.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Error"}
  /api/v1/jobs/{id}/diagnostics:
    parameters:
      - $ref: "#/components/parameters/Id"
    get:
      summary: The diagnostics records of a job (one per output time).
      parameters:
        - {name: format, in: query, schema: {type: string, enum: [json, csv], default: json}}
      responses:
        "200":
          description: The engine records, as a JSON array or as CSV with a header line.
          content:
            application/json:
              schema:
                type: array
                items: {$ref: "#/components/schemas/Record"}
            text/csv: {}
        "400":
          $ref: "#/components/responses/BadRequest"
        "401":
          $ref: "#/components/responses/Unauthorized"
        "404":
          $ref: "#/components/responses/NotFound"
  /api/v1/jobs/{id}/frames:
    parameters:
      - $ref: "#/components/parameters/Id"
    get:
      summary: The stored frames of a job.
      responses:
        "200":
          description: Frame list.
          content:
            application/json:
              schema:
                type: object
                properties:
                  job: {type: string}
                  count: {type: integer}
                  frames:
                    type: array
                    items:
                      type: object
                      properties:
                        index: {type: integer}
                        step: {type: integer}
                        time: {type: number}
                        particles: {type: integer}
        "401":
          $ref: "#/components/responses/Unauthorized"
        "404":
          $ref: "#/components/responses/NotFound"
  /api/v1/jobs/{id}/frames/{n}:
    parameters:
      - $ref: "#/components/parameters/Id"
      - {name: n, in: path, required: true, schema: {type: integer, minimum: 0}}
    get:
      summary: One stored frame, binary (as on the socket, see api/frames.md) or VTU for ParaView.
      parameters:
        - {name: format, in: query, schema: {type: string, enum: [binary, vtu], default: binary}}
      responses:
        "200":
          description: The frame.
          content:
            application/octet-stream: {}
            application/xml: {}
        "400":
          $ref: "#/components/responses/BadRequest"
        "401":
          $ref: "#/components/responses/Unauthorized"
        "404":
          $ref: "#/components/responses/NotFound"
  /api/v1/jobs/{id}/stream:
    parameters:
      - $ref: "#/components/parameters/Id"
    get:
      summary: WebSocket stream of a job.
      description: |
        Messages: first a text `{"type": "meta", ...}` (particles, fields, phase, phases, domain,
        walls with their contact angles, time), then binary frames (api/frames.md), text
        `{"type": "diagnostics", "index": K, ...engine record}` and finally
        `{"type": "status", "status": ..., "reason": ..., "summary": {...}}`, then a close.
        A late client first gets the latest frame and the whole diagnostics history. Frames may be
        dropped for a slow client (latest wins); diagnostics and status never are. A finished job
        replays its stored frames at `fps` per second.
      parameters:
        - {name: fps, in: query, description: "frames per second (capped by the server's limit)", schema: {type: number}}
        - {name: frames, in: query, description: "false: no replay of stored frames", schema: {type: boolean, default: true}}
        - {name: token, in: query, description: "bearer token, for browsers", schema: {type: string}}
      responses:
        "101":
          description: Switching to the WebSocket protocol.
        "400":
          $ref: "#/components/responses/BadRequest"
        "401":
          $ref: "#/components/responses/Unauthorized"
        "404":
          $ref: "#/components/responses/NotFound"
components:
  securitySchemes:
    bearer:
      type: http
      scheme: bearer
  parameters:
    Id:
      name: id
      in: path
      required: true
      description: Job id (lowercase hex); anything else is a 404.
      schema: {type: string, pattern: "^[0-9a-f]{1,64}$"}
  responses:
    BadRequest:
      description: Malformed JSON, too deeply nested JSON, a bad query parameter, or not a WebSocket upgrade.
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
    Unauthorized:
      description: Missing or wrong bearer token.
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
    NotFound:
      description: No such job, frame or route.
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
  schemas:
    Report:
      type: object
      required: [format, generated, machine, version, quick, threads, cases]
      properties:
        format: {type: integer, description: Report format version (1).}
        generated: {type: string, description: "When it was measured, UTC ISO 8601."}
        machine:
          type: object
          properties:
            cpu: {type: string}
            cores: {type: integer}
            os: {type: string}
        version: {type: string}
        quick: {type: boolean, description: The quick (small-resolution) case list.}
        threads: {type: integer, description: Threads per run.}
        total_wall_seconds: {type: number}
        plots:
          type: array
          items:
            type: object
            properties:
              file: {type: string}
              title: {type: string}
        cases:
          type: array
          items:
            type: object
            properties:
              id: {type: string, description: "Case id, e.g. static-drop, sessile-60; the same for every code."}
              title: {type: string}
              code: {type: string, description: "meniscus, or a peer code (gerris, pysph)."}
              setup: {type: string}
              resolution_name: {type: string, description: "What the resolution counts, e.g. R/dx."}
              metrics:
                type: array
                items:
                  type: object
                  properties:
                    key: {type: string}
                    unit: {type: string, enum: [relative, degrees, box_width, absolute]}
                    target: {type: number, description: "met when |error| <= target"}
                    source: {type: string}
              runs:
                type: array
                items:
                  type: object
                  properties:
                    resolution: {type: number}
                    params: {type: object}
                    status: {type: string, enum: [completed, diverged, cancelled, failed]}
                    reason: {type: string}
                    particles: {type: integer}
                    wall_particles: {type: integer}
                    steps: {type: integer}
                    time: {type: number, description: Simulated time reached (s).}
                    wall_seconds: {type: number}
                    cpu_seconds: {type: [number, "null"]}
                    metrics:
                      type: array
                      items:
                        type: object
                        properties:
                          key: {type: string}
                          error: {type: [number, "null"]}
                          met: {type: boolean}
                    errors: {type: object}
                    exact: {type: object}
                    measured: {type: object}
                    angle_history:
                      type: array
                      description: "[t (s), left angle, right angle (deg)] per output record"
                      items: {type: array}
              orders:
                type: array
                items:
                  type: object
                  properties:
                    metric: {type: string}
                    order: {type: [number, "null"]}
                    pairwise: {type: array, items: {type: [number, "null"]}}
                    points: {type: integer}
    Error:
      type: object
      required: [error]
      properties:
        error: {type: string}
        field: {type: string, description: "JSON path of the offending field (422 only)"}
    PresetRequest:
      type: object
      required: [preset]
      additionalProperties: false
      properties:
        preset: {type: string}
        params:
          type: object
          additionalProperties: true
    Scene:
      type: object
      description: The engine's scene format (domain, boundaries, spacing, phases, regions, time, output, ...).
      required: [domain, spacing, phases, time]
      additionalProperties: true
    Preset:
      type: object
      properties:
        name: {type: string}
        description: {type: string}
        params:
          type: array
          items:
            type: object
            properties:
              name: {type: string}
              default: {type: number}
              min: {type: number}
              max: {type: number}
              description: {type: string}
    Record:
      type: object
      description: An engine diagnostics record (time, step, dt, max_speed, kinetic_energy, pressure_iterations, ...); non-finite values are null.
      additionalProperties:
        type: number
        nullable: true
    Job:
      type: object
      required: [id, status, progress, created_at]
      properties:
        id: {type: string}
        name: {type: string}
        status: {type: string, enum: [queued, running, completed, diverged, cancelled, failed]}
        progress: {type: number, minimum: 0, maximum: 1}
        step: {type: integer}
        created_at: {type: string, format: date-time}
        started_at: {type: string, format: date-time, nullable: true}
        finished_at: {type: string, format: date-time, nullable: true}
        preset: {type: string, nullable: true}
        attempts: {type: integer, description: "times a worker claimed it"}
        resumed_from_step: {type: integer, nullable: true}
        checkpoint_step: {type: integer, nullable: true}
        cancel_requested: {type: boolean}
        reason: {type: string}
        scene: {$ref: "#/components/schemas/Scene"}
        summary:
          type: object
          description: >-
            The engine's run summary (what `meniscus run` writes as summary.json). Its `warnings`
            (absent when none) list what makes a completed run's numbers doubtful, each
            {code, message, time (s, first seen), side?}: `capillary_length_unresolved`,
            `cap_unresolved`, `contact_line_lost`, `arc_misses_wall`, `wall_reached`, `liquid_area_changed`,
            `contour_area_changed`,
            `not_settled`.
