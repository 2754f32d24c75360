// SPDX-License-Identifier: GPL-3.0-or-later
// Test probe for the MeshLab GUI tests, LD_PRELOADed into an unmodified MeshLab. It only looks:
// the tests drive MeshLab through the X server (xdotool), as a user would, and ask the probe
// where things are and what they show. On the local socket named by $SDSTYLIZE_GUI_PROBE it
// answers one-line commands with one line of JSON:
//   ping      {"pid": ...}
//   widgets   every visible top-level window and its visible widgets, with global geometry,
//             texts, tooltips, values and, inside grid layouts, the cell (a filter dialog's
//             parameter rows are grid rows: label, editor, help)
//   menus     the main window's menu bar as a tree of action texts
//   clipboard the clipboard's text (e.g. after a filter dialog's "Copy PyMeshLab call")
//   latency   the inputs seen since the last call, each with the time from its arrival to the
//             event loop going idle again (after whatever it triggered and the repaint), and
//             to the start of the first repaint of the 3D view; inputs that arrive before
//             MeshLab is idle again count with the first
#include <QAbstractButton>
#include <QAbstractEventDispatcher>
#include <QAbstractSlider>
#include <QAction>
#include <QApplication>
#include <QClipboard>
#include <QComboBox>
#include <QDockWidget>
#include <QElapsedTimer>
#include <QGridLayout>
#include <QJsonArray>
#include <QJsonDocument>
#include <QJsonObject>
#include <QKeyEvent>
#include <QLabel>
#include <QLineEdit>
#include <QLocalServer>
#include <QLocalSocket>
#include <QMainWindow>
#include <QMenu>
#include <QMenuBar>
#include <QMessageBox>
#include <QPlainTextEdit>
#include <QTextEdit>
#include <QTimer>
#include <QTreeWidget>

#include <functional>

#include <unistd.h>

namespace {

QJsonObject rect_json(const QWidget* w, const QRect& local) {
  const QPoint p = w->mapToGlobal(local.topLeft());
  return {{"x", p.x()}, {"y", p.y()}, {"w", local.width()}, {"h", local.height()}};
}

QString id_of(const QObject* o) {
  return QString::number(reinterpret_cast<quintptr>(o), 16);
}

QJsonArray actions_json(const QWidget* owner, const QList<QAction*>& actions,
                        const std::function<QRect(QAction*)>& geometry) {
  QJsonArray out;
  for (QAction* a : actions) {
    if (!a->isVisible()) continue;
    QJsonObject j{{"text", a->text()},
                  {"enabled", a->isEnabled()},
                  {"separator", a->isSeparator()},
                  {"submenu", a->menu() != nullptr}};
    if (geometry) j["rect"] = rect_json(owner, geometry(a));
    out.append(j);
  }
  return out;
}

QJsonArray tree_items_json(QTreeWidgetItem* parent) {
  QJsonArray out;
  for (int i = 0; i < parent->childCount(); ++i) {
    QTreeWidgetItem* item = parent->child(i);
    QJsonArray texts;
    for (int c = 0; c < item->columnCount(); ++c) texts.append(item->text(c));
    out.append(QJsonObject{{"texts", texts}, {"children", tree_items_json(item)}});
  }
  return out;
}

bool layout_contains(const QLayout* layout, const QWidget* w) {
  for (int i = 0; i < layout->count(); ++i) {
    QLayoutItem* item = layout->itemAt(i);
    if (item->widget() == w) return true;
    if (item->layout() && layout_contains(item->layout(), w)) return true;
  }
  return false;
}

// The cell of w in its parent's grid layout, if it has one (nested box layouts included).
void add_grid_cell(const QWidget* w, QJsonObject& j) {
  const QWidget* parent = w->parentWidget();
  const auto* grid = parent ? qobject_cast<const QGridLayout*>(parent->layout()) : nullptr;
  if (!grid) return;
  for (int i = 0; i < grid->count(); ++i) {
    QLayoutItem* item = grid->itemAt(i);
    if (item->widget() == w || (item->layout() && layout_contains(item->layout(), w))) {
      int row, column, row_span, column_span;
      grid->getItemPosition(i, &row, &column, &row_span, &column_span);
      j["grid"] = QJsonObject{{"layout", id_of(grid)}, {"row", row}, {"column", column}};
      return;
    }
  }
}

QJsonObject widget_json(QWidget* w) {
  QJsonObject j{{"id", id_of(w)},
                {"class", w->metaObject()->className()},
                {"name", w->objectName()},
                {"rect", rect_json(w, w->rect())},
                {"enabled", w->isEnabled()},
                {"focus", w->hasFocus()}};
  if (!w->toolTip().isEmpty()) j["tooltip"] = w->toolTip();
  if (w->isWindow()) j["title"] = w->windowTitle();
  add_grid_cell(w, j);
  if (auto* b = qobject_cast<QAbstractButton*>(w)) {
    j["text"] = b->text();
    if (b->isCheckable()) j["checked"] = b->isChecked();
  } else if (auto* l = qobject_cast<QLabel*>(w)) {
    j["text"] = l->text();
  } else if (auto* e = qobject_cast<QLineEdit*>(w)) {
    j["text"] = e->text();
  } else if (auto* s = qobject_cast<QAbstractSlider*>(w)) {
    j["value"] = s->value();
    j["minimum"] = s->minimum();
    j["maximum"] = s->maximum();
  } else if (auto* c = qobject_cast<QComboBox*>(w)) {
    j["text"] = c->currentText();
    QJsonArray items;
    for (int i = 0; i < c->count(); ++i) items.append(c->itemText(i));
    j["items"] = items;
  } else if (auto* t = qobject_cast<QTextEdit*>(w)) {
    j["text"] = t->toPlainText();
  } else if (auto* p = qobject_cast<QPlainTextEdit*>(w)) {
    j["text"] = p->toPlainText();
  } else if (auto* tree = qobject_cast<QTreeWidget*>(w)) {
    j["items"] = tree_items_json(tree->invisibleRootItem());
  } else if (auto* bar = qobject_cast<QMenuBar*>(w)) {
    j["actions"] =
        actions_json(w, bar->actions(), [bar](QAction* a) { return bar->actionGeometry(a); });
  } else if (auto* menu = qobject_cast<QMenu*>(w)) {
    j["text"] = menu->title();
    j["actions"] =
        actions_json(w, menu->actions(), [menu](QAction* a) { return menu->actionGeometry(a); });
  } else if (auto* dock = qobject_cast<QDockWidget*>(w)) {
    j["text"] = dock->windowTitle();
    j["floating"] = dock->isFloating();
  }
  if (auto* box = qobject_cast<QMessageBox*>(w)) j["text"] = box->text();
  return j;
}

void collect(QWidget* w, QJsonArray& out) {
  out.append(widget_json(w));
  for (QObject* child : w->children()) {
    auto* c = qobject_cast<QWidget*>(child);
    if (c && !c->isWindow() && c->isVisible()) collect(c, out);
  }
}

QJsonArray windows_json() {
  QJsonArray out;
  for (QWidget* top : QApplication::topLevelWidgets()) {
    if (!top->isVisible()) continue;
    QJsonArray widgets;
    collect(top, widgets);
    out.append(QJsonObject{{"id", id_of(top)},
                           {"class", top->metaObject()->className()},
                           {"title", top->windowTitle()},
                           {"modal", top->isModal()},
                           {"active", top->isActiveWindow()},
                           {"rect", rect_json(top, top->rect())},
                           {"widgets", widgets}});
  }
  return out;
}

QJsonObject menu_tree(QMenu* menu) {
  QJsonArray children;
  for (QAction* a : menu->actions()) {
    if (a->isSeparator()) continue;
    if (a->menu())
      children.append(menu_tree(a->menu()));
    else
      children.append(QJsonObject{{"text", a->text()}, {"enabled", a->isEnabled()}});
  }
  return {{"text", menu->title()}, {"children", children}};
}

QJsonArray menus_json() {
  QJsonArray out;
  for (QWidget* top : QApplication::topLevelWidgets()) {
    auto* main = qobject_cast<QMainWindow*>(top);
    if (!main || !main->menuWidget()) continue;
    for (QAction* a : main->menuBar()->actions())
      if (a->menu()) out.append(menu_tree(a->menu()));
  }
  return out;
}

// Times each input from the X server (a key or button press) until the event loop is about
// to wait with nothing left to do: the filter re-run it triggered, the mesh update and the
// repaint all happen in between.
class Probe : public QObject {
 public:
  explicit Probe(const QString& socket_path) {
    clock_.start();
    qApp->installEventFilter(this);
    QLocalServer::removeServer(socket_path);
    if (!server_.listen(socket_path))
      qWarning("gui_probe: cannot listen on %s: %s", qUtf8Printable(socket_path),
               qUtf8Printable(server_.errorString()));
    connect(&server_, &QLocalServer::newConnection, this, &Probe::accept);
    connect(QAbstractEventDispatcher::instance(), &QAbstractEventDispatcher::aboutToBlock, this,
            &Probe::about_to_block);
  }

 protected:
  bool eventFilter(QObject* target, QEvent* event) override {
    // When the 3D view (MeshLab's GLArea) starts redrawing after the input.
    if (pending_ && event->type() == QEvent::Paint && !pending_input_.contains("paint_ms") &&
        target->inherits("QGLWidget"))
      pending_input_["paint_ms"] = (clock_.nsecsElapsed() - pending_start_) / 1e6;
    const bool input =
        event->type() == QEvent::KeyPress || event->type() == QEvent::MouseButtonPress;
    if (input && event->spontaneous() && !pending_) {
      pending_ = true;
      pending_start_ = clock_.nsecsElapsed();
      QString what = event->type() == QEvent::KeyPress
                         ? "key " + QString::number(static_cast<QKeyEvent*>(event)->key())
                         : QString("button");
      pending_input_ = QJsonObject{{"input", what},
                                   {"class", target->metaObject()->className()},
                                   {"name", target->objectName()},
                                   {"start_ms", pending_start_ / 1e6}};
    }
    return false;
  }

 private:
  void about_to_block() {
    if (!pending_ || QAbstractEventDispatcher::instance()->hasPendingEvents()) return;
    pending_input_["latency_ms"] = (clock_.nsecsElapsed() - pending_start_) / 1e6;
    latencies_.append(pending_input_);
    pending_ = false;
  }

  void accept() {
    while (QLocalSocket* socket = server_.nextPendingConnection()) {
      connect(socket, &QLocalSocket::readyRead, this, [this, socket] { answer(socket); });
      connect(socket, &QLocalSocket::disconnected, socket, &QObject::deleteLater);
    }
  }

  void answer(QLocalSocket* socket) {
    while (socket->canReadLine()) {
      const QString command = QString::fromUtf8(socket->readLine()).trimmed();
      QJsonDocument reply;
      if (command == "ping") {
        reply = QJsonDocument(QJsonObject{{"pid", static_cast<qint64>(getpid())}});
      } else if (command == "widgets") {
        reply = QJsonDocument(windows_json());
      } else if (command == "menus") {
        reply = QJsonDocument(menus_json());
      } else if (command == "clipboard") {
        reply = QJsonDocument(QJsonObject{{"text", QApplication::clipboard()->text()}});
      } else if (command == "latency") {
        reply = QJsonDocument(latencies_);
        latencies_ = QJsonArray();
      } else {
        reply = QJsonDocument(QJsonObject{{"error", "unknown command: " + command}});
      }
      socket->write(reply.toJson(QJsonDocument::Compact) + "\n");
      socket->flush();
    }
  }

  QLocalServer server_;
  QElapsedTimer clock_;
  bool pending_ = false;
  qint64 pending_start_ = 0;
  QJsonObject pending_input_;
  QJsonArray latencies_;
};

void start_probe() {
  const QByteArray path = qgetenv("SDSTYLIZE_GUI_PROBE");
  // Only in a QApplication (MeshLab), never in a helper process that inherits LD_PRELOAD.
  if (path.isEmpty() || !qobject_cast<QApplication*>(QCoreApplication::instance())) return;
  // Started from the event loop, once QApplication is fully constructed.
  QTimer::singleShot(0, qApp, [path] { new Probe(QString::fromLocal8Bit(path)); });
}

}  // namespace

Q_COREAPP_STARTUP_FUNCTION(start_probe)
