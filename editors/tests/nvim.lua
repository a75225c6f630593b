-- A test in a real editor (issue 16 item 4): headless Neovim opens a spec, attaches
-- `robc lsp` with its built-in client and checks the diagnostic it shows. Run by
-- editors/test.sh as
--   ROBC=path/to/robc EXPECT_NAME=Iyyy nvim --headless --clean -c 'luafile nvim.lua' FILE.rt
-- The script finds the line and column where the unknown name EXPECT_NAME is written and
-- requires Neovim's diagnostic there: code E0101, the message, the exact columns; and a
-- hover on the uncertain parameter. Written for Neovim 0.7 (Debian 12) and later.
local robc = os.getenv('ROBC')
local name = os.getenv('EXPECT_NAME')
local function finish(ok, message)
  io.stdout:write((ok and 'nvim: ok: ' or 'nvim: FAILED: ') .. message .. '\n')
  io.stdout:flush()
  vim.cmd(ok and 'qall!' or 'cquit! 1')
end

local buf = vim.api.nvim_get_current_buf()
local client = vim.lsp.start_client({
  name = 'robc',
  cmd = { robc, 'lsp' },
  root_dir = vim.fn.getcwd(),
})
if not client then
  finish(false, 'robc lsp did not start')
  return
end
vim.lsp.buf_attach_client(buf, client)

-- Where the error is: the first line that uses the name (0-based line, byte column).
local line, col
for i, text in ipairs(vim.api.nvim_buf_get_lines(buf, 0, -1, false)) do
  local s = text:find(name .. '%f[^%w_]')
  if s and not text:match('^%s*//') then
    line, col = i - 1, s - 1
    break
  end
end
if not line then
  finish(false, 'the spec does not use ' .. name)
  return
end

local shown = vim.wait(120000, function()
  return #vim.diagnostic.get(buf) > 0
end, 50)
if not shown then
  finish(false, 'no diagnostic within two minutes')
  return
end
local d = vim.diagnostic.get(buf)
if #d ~= 1 then
  finish(false, #d .. ' diagnostics, expected 1: ' .. vim.inspect(d))
  return
end
d = d[1]
local want_message = 'unknown name `' .. name .. '`'
local checks = {
  { d.code == 'E0101', 'code ' .. tostring(d.code) },
  { d.severity == vim.diagnostic.severity.ERROR, 'severity ' .. tostring(d.severity) },
  { d.lnum == line, 'line ' .. d.lnum .. ', expected ' .. line },
  { d.col == col, 'column ' .. d.col .. ', expected ' .. col },
  { d.end_lnum == line and d.end_col == col + #name, 'end ' .. d.end_lnum .. ':' .. d.end_col },
  { d.message:sub(1, #want_message) == want_message, 'message ' .. d.message },
  { d.source == 'robc', 'source ' .. tostring(d.source) },
}
for _, c in ipairs(checks) do
  if not c[1] then
    finish(false, c[2])
    return
  end
end

-- A hover through the server: on the uncertain parameter, its interval.
local hline, hcol
for i, text in ipairs(vim.api.nvim_buf_get_lines(buf, 0, -1, false)) do
  local s = text:find('uncertain ', 1, true)
  if s and not text:match('^%s*//') then
    hline, hcol = i - 1, s - 1 + #'uncertain '
    break
  end
end
local hover = vim.lsp.buf_request_sync(buf, 'textDocument/hover', {
  textDocument = { uri = vim.uri_from_bufnr(buf) },
  position = { line = hline, character = hcol },
}, 20000)
local hover_text = ''
for _, r in pairs(hover or {}) do
  if r.result and r.result.contents then
    hover_text = r.result.contents.value or ''
  end
end
if not hover_text:find('interval', 1, true) then
  finish(false, 'hover on the uncertain parameter: ' .. vim.inspect(hover))
  return
end

finish(true, string.format('%s:%d:%d %s: %s', vim.api.nvim_buf_get_name(buf), d.lnum + 1,
  d.col + 1, d.code, d.message:gsub('\n.*', '')))
