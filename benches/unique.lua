-- wrk script: POST the scenario document at $SCENARIO, every request a new scenario (all its
-- durations scaled by 1 + n·1e-9), so that neither single flight nor a cache absorbs the load.
-- Used by benches/load.sh and benches/soak.sh.
wrk.method = "POST"
wrk.headers["Content-Type"] = "application/json"
local f = assert(io.open(assert(os.getenv("SCENARIO"), "SCENARIO is not set"), "r"))
local template = f:read("*a")
f:close()
local n = 0
request = function()
  n = n + 1
  local body = template:gsub('"duration":%s*([%d%.eE+-]+)', function(x)
    return '"duration": ' .. string.format("%.15g", tonumber(x) * (1 + n * 1e-9))
  end)
  return wrk.format(nil, nil, nil, body)
end
