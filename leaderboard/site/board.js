// The leaderboard table: sort by any column header, filter columns by task and split and rows by
// round. The data comes from the page's <script type="application/json" id="board-data">; text
// is only ever inserted with textContent.
(function () {
  "use strict";

  const data = JSON.parse(document.getElementById("board-data").textContent);
  const table = document.getElementById("board");
  const body = table.tBodies[0];
  const headers = Array.from(table.tHead.rows[0].cells);
  const rows = Array.from(body.rows);
  const filters = {
    task: document.getElementById("filter-task"),
    split: document.getElementById("filter-split"),
    round: document.getElementById("filter-round"),
  };
  let sorted = { col: 0, dir: 1 };

  function fill(select, values) {
    values.forEach(function (value) {
      const option = document.createElement("option");
      option.value = value;
      option.textContent = value;
      select.appendChild(option);
    });
  }

  function valueOf(row, col) {
    return data.rows[Number(row.dataset.row)].values[col];
  }

  function compare(col, dir, numeric) {
    return function (a, b) {
      const x = valueOf(a, col);
      const y = valueOf(b, col);
      if (x === null && y === null) return Number(a.dataset.row) - Number(b.dataset.row);
      if (x === null) return 1; // no value: always last
      if (y === null) return -1;
      const order = numeric ? x - y : String(x).localeCompare(String(y), undefined, { sensitivity: "base" });
      return order !== 0 ? dir * order : Number(a.dataset.row) - Number(b.dataset.row);
    };
  }

  function sortBy(col) {
    const numeric = data.columns[col].type === "num";
    const first = numeric && col !== 0 ? -1 : 1; // numbers: highest first; rank and text: ascending
    const dir = sorted.col === col ? -sorted.dir : first;
    rows.slice().sort(compare(col, dir, numeric)).forEach(function (row) {
      body.appendChild(row);
    });
    headers.forEach(function (th, i) {
      if (i === col) th.setAttribute("aria-sort", dir > 0 ? "ascending" : "descending");
      else th.removeAttribute("aria-sort");
    });
    sorted = { col: col, dir: dir };
  }

  function applyFilters() {
    const task = filters.task.value;
    const split = filters.split.value;
    const round = filters.round.value;
    data.columns.forEach(function (column, i) {
      const hide = (task !== "" && column.task !== undefined && column.task !== task) ||
        (split !== "" && column.split !== undefined && column.split !== split);
      headers[i].hidden = hide;
      rows.forEach(function (row) {
        row.cells[i].hidden = hide;
      });
    });
    rows.forEach(function (row) {
      row.hidden = round !== "" && data.rows[Number(row.dataset.row)].round !== round;
    });
  }

  fill(filters.task, data.tasks);
  fill(filters.split, data.splits);
  fill(filters.round, data.rounds);
  Object.keys(filters).forEach(function (key) {
    filters[key].addEventListener("change", applyFilters);
  });
  headers.forEach(function (th, i) {
    th.addEventListener("click", function () {
      sortBy(i);
    });
    th.addEventListener("keydown", function (event) {
      if (event.key === "Enter" || event.key === " ") {
        event.preventDefault();
        sortBy(i);
      }
    });
  });
  headers[0].setAttribute("aria-sort", "ascending");
})();
