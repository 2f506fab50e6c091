;; GSR-Bench meta-skill domain: pick, place on, place inside, open, close,
;; turn on, turn off.  Typed STRIPS: no negative preconditions, no
;; quantifiers, no conditional effects, so pyperplan, Fast Downward (also its
;; optimal configurations) and unified-planning all read it as it is.
;;
;; Where a negative precondition would be natural we keep a complementary
;; pair of fluents instead: opened/closed, turned-on/turned-off, full/empty,
;; folded/unfolded, clear (nothing on top), uncontained (not inside anything)
;; and handempty.  The compiler (gsr_sym.compile) derives clear, uncontained
;; and handempty from the scene graph; they never appear in it.
;;
;; Physical constraints encoded here (docs/domain.md explains each):
;; - one gripper: pick needs handempty; open/close/turn-on/turn-off need it too;
;; - only a movable object with nothing on top of it can be picked;
;; - furniture is never movable, so it cannot be picked;
;; - a container with a lid (box, drawer, appliance door) must be open to put
;;   things in or take them out;
;; - boxes stack: a closed box is a support; an open one is not, and a box with
;;   something on it cannot be opened;
;; - drawers are parts of a cabinet; an open drawer blocks opening the drawer
;;   directly below it: (guard ?u ?x) names the drawer that must be closed
;;   before ?x opens (?u = ?x when nothing blocks ?x);
;; - things stack only outside containers, and only packable things go inside;
;; - furniture surfaces (table, floor, cabinet top) hold any number of things;
;; - a held object is not clear, so nothing can be placed on or in the thing
;;   in the gripper (place on X never makes X stand on itself).
(define (domain gsr)
  (:requirements :strips :typing)
  (:types
    physical color - object
    furniture movable part appliance - physical
    item box - movable
    drawer lid - part
    ;; categories of the scene-graph taxonomy (domains/gsr.taxonomy.json)
    table floor cabinet shelf counter - furniture
    cube mug chair book milk popcorn ketchup mustard can bottle fruit plate bowl tray - item
    mayo bbq_sauce orange_juice yogurt butter cream_cheese tomato_sauce cookies tuna corn - item
    pan pot cutting_board basket colander vase plant - item
    coffee_machine microwave fridge oven dishwasher espresso_machine toaster kettle blender - appliance
    rice_cooker air_fryer mixer juicer food_processor lamp - appliance)

  (:predicates
    ;; robot
    (handempty)
    (holding ?o - movable)
    ;; spatial relations (the scene graph's ontop / inside; under and contains
    ;; are their inverses)
    (ontop ?o - physical ?s - physical)
    (inside ?o - physical ?c - physical)
    (clear ?x - physical)
    (uncontained ?x - physical)
    ;; object states
    (opened ?x - physical)
    (closed ?x - physical)
    (turned-on ?x - appliance)
    (turned-off ?x - appliance)
    (full ?x - physical)
    (empty ?x - physical)
    (folded ?x - physical)
    (unfolded ?x - physical)
    ;; static facts from the taxonomy and the scene graph's parts
    (support ?x - physical)
    (container ?x - physical)
    (openable ?x - physical)
    (packable ?x - movable)
    (guard ?u - physical ?x - physical)
    (part-of ?p - part ?w - physical)
    (has-color ?x - physical ?c - color))

  ;; pick X where X stands on S
  (:action pick
    :parameters (?o - movable ?s - physical)
    :precondition (and (handempty) (clear ?o) (ontop ?o ?s))
    :effect (and (holding ?o) (clear ?s) (not (ontop ?o ?s)) (not (clear ?o)) (not (handempty))))

  ;; pick X where X is inside C
  (:action pick-out
    :parameters (?o - movable ?c - physical)
    :precondition (and (handempty) (clear ?o) (inside ?o ?c) (opened ?c))
    :effect (and (holding ?o) (uncontained ?o) (not (inside ?o ?c)) (not (clear ?o)) (not (handempty))))

  ;; place on a furniture surface (unlimited room)
  (:action place-on-surface
    :parameters (?o - movable ?s - furniture)
    :precondition (and (holding ?o) (support ?s))
    :effect (and (ontop ?o ?s) (clear ?o) (handempty) (not (holding ?o))))

  ;; place on a movable support (a cube, a chair, a plate): one thing at a time
  (:action place-on
    :parameters (?o - movable ?s - item)
    :precondition (and (holding ?o) (support ?s) (clear ?s) (uncontained ?s))
    :effect (and (ontop ?o ?s) (clear ?o) (handempty) (not (holding ?o)) (not (clear ?s))))

  ;; stack on a box: its lid must be closed
  (:action place-on-box
    :parameters (?o - movable ?s - box)
    :precondition (and (holding ?o) (clear ?s) (closed ?s) (uncontained ?s))
    :effect (and (ontop ?o ?s) (clear ?o) (handempty) (not (holding ?o)) (not (clear ?s))))

  (:action place-inside
    :parameters (?o - movable ?c - physical)
    :precondition (and (holding ?o) (packable ?o) (container ?c) (opened ?c) (clear ?c))
    :effect (and (inside ?o ?c) (clear ?o) (handempty) (not (holding ?o)) (not (uncontained ?o))))

  (:action open
    :parameters (?x - physical ?u - physical)
    :precondition (and (handempty) (openable ?x) (closed ?x) (clear ?x) (guard ?u ?x) (closed ?u))
    :effect (and (opened ?x) (not (closed ?x))))

  (:action close
    :parameters (?x - physical)
    :precondition (and (handempty) (openable ?x) (opened ?x))
    :effect (and (closed ?x) (not (opened ?x))))

  (:action turn-on
    :parameters (?a - appliance)
    :precondition (and (handempty) (turned-off ?a))
    :effect (and (turned-on ?a) (not (turned-off ?a))))

  (:action turn-off
    :parameters (?a - appliance)
    :precondition (and (handempty) (turned-on ?a))
    :effect (and (turned-off ?a) (not (turned-on ?a)))))
