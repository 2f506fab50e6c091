;; Household manipulation domain: the gsr meta-skills over a data-driven taxonomy
;; (domains/household.taxonomy.json), plus "place next to X".  Typed STRIPS, like gsr.pddl:
;; no negative preconditions, quantifiers or conditional effects.  No name is a word of PDDL 3
;; (the capacity predicate is room-for, not within: VAL and other tools read within as a keyword).
;;
;; What a thing affords is data of its category, compiled to static facts:
;;   (support x)        things can be placed on it; the room on top is its category's:
;;                      furniture has unlimited room (place-on-surface) or a count,
;;                      an item support of capacity 1 holds one thing (place-on needs it clear),
;;                      one of capacity N > 1 (a tray holds 3), like counted furniture (a
;;                      shelf holds 4), counts what it holds: (level s n) it holds n things,
;;                      (room-for s m) it has room for m, over count objects count0 < count1 <
;;                      ... linked by (succ n m) (the -counted actions, pick-last); every other
;;                      object is (uncounted x), which the uncounted actions need of the support
;;   (container x)      things can be placed inside: any number ((inner-uncounted x): place-inside,
;;                      pick-out) or a counted number (a bowl holds 3, a basket 6): (inner-level c n)
;;                      it holds n things inside, (inner-within c m) it has room for m, over the
;;                      same count objects (place-inside-counted, pick-out-counted)
;;   (fits o c)         o is graspable and no bigger than what c holds (sizes in the taxonomy),
;;                      so a bowl goes into a drawer and a cup into a bowl, never the reverse
;;   (bears s o)        o is no bigger than the one-thing support s; what an object carries
;;                      (inside it, or on what is inside) is smaller than it, so nothing is
;;                      ever placed onto something it carries
;;   (openable x)       it has a lid or door, or is a drawer
;;   (switchable x)     it can be turned on and off (a stove, a lamp, a toaster)
;; Graspable categories are the types under movable: small appliances too.
;; A stove is a furniture-typed support that is switchable; a microwave is a container, a
;; support and switchable.  Region nodes (a named area of a support, optionally anchored to an
;; object) are supports of type region under furniture: "place on REGION" is place-on-surface.
;; "place next to X" adds (beside o x) and (beside x o): the scene graph's beside edge.  An
;; object stands beside at most one other by this action ((apart x): it is beside nothing),
;; and pick-beside deletes the pair when either end is picked.
;; Goals may also say (beside a b) (also nextto) and (under a b): the compiler reads them as
;; "a on a region anchored beside / under b, or a and b on one furniture surface" and
;; "a on a region beneath b" (docs/household.md#next-to-and-under).
;; Substances (BEHAVIOR's particle systems: dust, stains, water, salt …) are objects of type
;; substance, related to things by fluents, never located: (covered x s) s is on x, (filled c s) c is
;; full of s, (contains c s) some s is in c, (saturated t s) t is soaked with s.  What a thing does
;; with them is BEHAVIOR's knowledge base, compiled to static facts: (removes t s) the tool t wipes s
;; off, (removes-soaked t s w) it does while soaked with w (a rag takes mud off only wet),
;; (absorbs t) it soaks up a liquid, (insource x s) x gives s (a sink water, a salt shaker salt;
;; (flows x): it needs no switch, else it gives s while turned on).  The skills: clean (the held tool
;; wipes s off x), soak (the held tool in a source or a container of s), fill (the held container
;; at a source), pour (some of what the held container holds into another), apply (the held
;; shaker, atomizer or container puts s on x).  They delete nothing but what they clean: pouring or
;; applying leaves some s where it came from.
;; Cloth (foldable x) is folded and unfolded with an empty gripper (fold, unfold).
;; Heat and cold: cook x (cookable) makes it cooked and hot and no longer frozen where a heat
;; source that is on heats it: on a stove-like source (heats-on h: on it, or in or on a vessel on
;; it), inside a toaster-like one (heats-in h) or inside a closed oven-like one (heats-shut h),
;; directly or in or on a vessel inside; freeze x (freezable) makes it frozen and no longer hot
;; inside a cold source (cools-in c), closed where it must be (cools-shut c: a fridge).
;; Cooking what a container holds: cook c turns the substance s it is filled with or holds into d
;; (cooks-into s d), which is then real, where heat reaches c as it would reach a thing.
;; Fixing: attach the held attachable x to an attachable y (a wreath on a nail), drape the held
;; drapeable x over y, overlay the held cloth x on y (a sheet on a bed); x is then on nothing, held
;; by y, and detach takes an attached x back into the empty gripper.
;; docs/household.md explains each choice; docs/departures.md lists what stays out.
(define (domain household)
  (:requirements :strips :typing)
  (:types
    physical color count - object
    furniture fixture movable part - physical
    item box - movable
    drawer lid compartment - part
    ;; categories of domains/household.taxonomy.json
    table floor counter shelf cabinet desk bed sofa sink stove microwave oven fridge dishwasher region - furniture
    dresser surface receptacle cupboard hatch fixed_appliance basin hatch_appliance cupboard_appliance - furniture
    washer dryer car substance - fixture
    cube mug cup book milk popcorn ketchup mustard can bottle fruit plate bowl tray - item
    mayo bbq_sauce orange_juice yogurt butter cream_cheese tomato_sauce cookies tuna corn - item
    pan pot cutting_board basket colander vase plant chair bag backpack jar caddy bucket - item
    toaster kettle blender lamp coffee_machine espresso_machine rice_cooker air_fryer mixer juicer - item
    food_processor printer alarm_clock laptop radio - item
    utensil towel pen toy food - item
    ;; what BEHAVIOR's knowledge base says of a synset no category above fits (docs/import.md)
    thing vessel lidded_vessel openable_thing appliance vessel_appliance openable_appliance lidded_appliance - item)

  (:predicates
    (handempty)
    (holding ?o - movable)
    (ontop ?o - physical ?s - physical)
    (inside ?o - physical ?c - physical)
    (clear ?x - physical)
    (uncontained ?x - physical)
    (opened ?x - physical)
    (closed ?x - physical)
    (turned-on ?x - physical)
    (turned-off ?x - physical)
    (full ?x - physical)
    (empty ?x - physical)
    (folded ?x - physical)
    (unfolded ?x - physical)
    (support ?x - physical)
    (container ?x - physical)
    (openable ?x - physical)
    (switchable ?x - physical)
    (fits ?o - movable ?c - physical)
    (bears ?s - physical ?o - movable)
    (guard ?u - physical ?x - physical)
    (part-of ?p - part ?w - physical)
    ;; a region named after an object: beside it (left/right/front/back/next to) or under it;
    ;; the goal relations (beside a b) and (under a b) are read through these (docs/household.md)
    (anchored ?r - region ?x - physical)
    (beneath ?r - region ?x - physical)
    (has-color ?x - physical ?c - color)
    ;; counted room on top (a support of capacity N > 1); count objects are not scene-graph nodes
    (uncounted ?s - physical)
    (level ?s - physical ?n - count)
    (room-for ?s - physical ?m - count)
    (succ ?n - count ?m - count)
    (zero ?n - count)
    (positive ?n - count)
    ;; counted room inside (a container of capacity N): the same count objects
    (inner-uncounted ?c - physical)
    (inner-level ?c - physical ?n - count)
    (inner-within ?c - physical ?m - count)
    ;; placed next to each other by place-next-to (both directions), and neither moved since
    (beside ?a - physical ?b - physical)
    (apart ?x - physical)
    ;; substances (BEHAVIOR's particle systems), above
    (covered ?x - physical ?s - substance)
    (filled ?c - physical ?s - substance)
    (contains ?c - physical ?s - substance)
    (saturated ?t - physical ?s - substance)
    (insource ?x - physical ?s - substance)
    (flows ?x - physical)
    (removes ?t - physical ?s - substance)
    (removes-soaked ?t - physical ?s - substance ?w - substance)
    (absorbs ?t - physical)
    ;; cloth (BEHAVIOR's cloth ability) folds and unfolds
    (foldable ?x - physical)
    ;; heat and cold (BEHAVIOR's heatSource / coldSource, cookable, freezable), below
    (cooked ?x - physical)
    (hot ?x - physical)
    (frozen ?x - physical)
    (cookable ?x - physical)
    (freezable ?x - physical)
    (heats-on ?h - physical)
    (heats-in ?h - physical)
    (heats-shut ?h - physical)
    (cools-in ?c - physical)
    (cools-shut ?c - physical)
    ;; what hangs on, is draped over or overlaid on what (BEHAVIOR's attachable, drapeable, cloth)
    (attached ?x - physical ?y - physical)
    (draped ?x - physical ?y - physical)
    (overlaid ?x - physical ?y - physical)
    (attachable ?x - physical)
    (drapeable ?x - physical)
    ;; a substance that exists (BEHAVIOR's real: one in the future state is made by a transition) and
    ;; what a substance becomes cooked (cooks-into water cooked_water: BEHAVIOR's substance cooking)
    (real ?s - substance)
    (cooks-into ?s - substance ?d - substance)
    ;; a full c poured into x fills it: x is a graspable container no bigger than c (the sizes)
    (pours-full ?c - physical ?x - physical))

  (:action pick
    :parameters (?o - movable ?s - physical)
    :precondition (and (handempty) (clear ?o) (ontop ?o ?s) (uncounted ?s) (apart ?o))
    :effect (and (holding ?o) (clear ?s) (not (ontop ?o ?s)) (not (clear ?o)) (not (handempty))))

  ;; off a support of counted room, something else staying on it
  (:action pick-counted
    :parameters (?o - movable ?s - physical ?n - count ?m - count)
    :precondition (and (handempty) (clear ?o) (ontop ?o ?s) (apart ?o) (level ?s ?m) (succ ?n ?m) (positive ?n))
    :effect (and (holding ?o) (level ?s ?n) (not (level ?s ?m)) (not (ontop ?o ?s)) (not (clear ?o))
                 (not (handempty))))

  ;; the last thing off a support of counted room: it is clear again
  (:action pick-last
    :parameters (?o - movable ?s - physical ?n - count ?m - count)
    :precondition (and (handempty) (clear ?o) (ontop ?o ?s) (apart ?o) (level ?s ?m) (succ ?n ?m) (zero ?n))
    :effect (and (holding ?o) (clear ?s) (level ?s ?n) (not (level ?s ?m)) (not (ontop ?o ?s)) (not (clear ?o))
                 (not (handempty))))

  ;; an object placed next to another (or with another placed next to it): the pair is no longer beside
  (:action pick-beside
    :parameters (?o - movable ?s - physical ?x - physical)
    :precondition (and (handempty) (clear ?o) (ontop ?o ?s) (uncounted ?s) (beside ?o ?x))
    :effect (and (holding ?o) (clear ?s) (apart ?o) (apart ?x) (not (beside ?o ?x)) (not (beside ?x ?o))
                 (not (ontop ?o ?s)) (not (clear ?o)) (not (handempty))))

  ;; the same off counted furniture (a shelf holds 4; furniture stays clear)
  (:action pick-beside-counted
    :parameters (?o - movable ?s - furniture ?x - physical ?n - count ?m - count)
    :precondition (and (handempty) (clear ?o) (ontop ?o ?s) (beside ?o ?x) (level ?s ?m) (succ ?n ?m))
    :effect (and (holding ?o) (apart ?o) (apart ?x) (level ?s ?n) (not (level ?s ?m)) (not (beside ?o ?x))
                 (not (beside ?x ?o)) (not (ontop ?o ?s)) (not (clear ?o)) (not (handempty))))

  (:action pick-out
    :parameters (?o - movable ?c - physical)
    :precondition (and (handempty) (clear ?o) (inside ?o ?c) (opened ?c) (inner-uncounted ?c))
    :effect (and (holding ?o) (uncontained ?o) (not (inside ?o ?c)) (not (clear ?o)) (not (handempty))))

  ;; out of a container of counted room (a bowl holds 3): one slot frees
  (:action pick-out-counted
    :parameters (?o - movable ?c - physical ?n - count ?m - count)
    :precondition (and (handempty) (clear ?o) (inside ?o ?c) (opened ?c) (inner-level ?c ?m) (succ ?n ?m))
    :effect (and (holding ?o) (uncontained ?o) (inner-level ?c ?n) (not (inner-level ?c ?m)) (not (inside ?o ?c))
                 (not (clear ?o)) (not (handempty))))

  ;; unlimited room: a table, a stove, a region of a table
  (:action place-on-surface
    :parameters (?o - movable ?s - furniture)
    :precondition (and (holding ?o) (support ?s) (uncounted ?s))
    :effect (and (ontop ?o ?s) (clear ?o) (handempty) (not (holding ?o))))

  ;; counted furniture (a shelf holds 4): the next count, within the capacity; furniture stays clear
  (:action place-on-surface-counted
    :parameters (?o - movable ?s - furniture ?n - count ?m - count)
    :precondition (and (holding ?o) (support ?s) (level ?s ?n) (succ ?n ?m) (room-for ?s ?m))
    :effect (and (ontop ?o ?s) (clear ?o) (handempty) (level ?s ?m) (not (level ?s ?n)) (not (holding ?o))))

  ;; a support that holds one thing: a plate, a bowl, a book; it bears things no bigger than
  ;; itself, so a stack may stand inside a container (a tray of food in the fridge) and still
  ;; nothing is put onto what it carries.  Only items: a box (whose lid is its top) takes a thing
  ;; only closed (place-on-box), as the verifier says
  (:action place-on
    :parameters (?o - movable ?s - item)
    :precondition (and (holding ?o) (support ?s) (clear ?s) (bears ?s ?o) (uncounted ?s))
    :effect (and (ontop ?o ?s) (clear ?o) (handempty) (not (holding ?o)) (not (clear ?s))))

  ;; a support of counted room (a tray holds 3): the next count, while it is within the capacity
  (:action place-on-counted
    :parameters (?o - movable ?s - physical ?n - count ?m - count)
    :precondition (and (holding ?o) (support ?s) (bears ?s ?o) (level ?s ?n) (succ ?n ?m) (room-for ?s ?m))
    :effect (and (ontop ?o ?s) (clear ?o) (handempty) (level ?s ?m) (not (level ?s ?n)) (not (holding ?o))
                 (not (clear ?s))))

  (:action place-on-box
    :parameters (?o - movable ?s - box)
    :precondition (and (holding ?o) (support ?s) (clear ?s) (closed ?s) (bears ?s ?o))
    :effect (and (ontop ?o ?s) (clear ?o) (handempty) (not (holding ?o)) (not (clear ?s))))

  (:action place-inside
    :parameters (?o - movable ?c - physical)
    :precondition (and (holding ?o) (fits ?o ?c) (container ?c) (opened ?c) (clear ?c) (inner-uncounted ?c))
    :effect (and (inside ?o ?c) (clear ?o) (handempty) (not (holding ?o)) (not (uncontained ?o))))

  ;; into a container of counted room (a bowl holds 3): the next count, within the capacity
  (:action place-inside-counted
    :parameters (?o - movable ?c - physical ?n - count ?m - count)
    :precondition (and (holding ?o) (fits ?o ?c) (container ?c) (opened ?c) (clear ?c) (inner-level ?c ?n)
                       (succ ?n ?m) (inner-within ?c ?m))
    :effect (and (inside ?o ?c) (clear ?o) (handempty) (inner-level ?c ?m) (not (inner-level ?c ?n))
                 (not (holding ?o)) (not (uncontained ?o))))

  ;; next to X: on the furniture X stands on, beside X (X beside nothing else so far)
  (:action place-next-to
    :parameters (?o - movable ?x - physical ?s - furniture)
    :precondition (and (holding ?o) (ontop ?x ?s) (support ?s) (uncounted ?s) (apart ?x))
    :effect (and (ontop ?o ?s) (clear ?o) (handempty) (beside ?o ?x) (beside ?x ?o) (not (holding ?o))
                 (not (apart ?o)) (not (apart ?x))))

  ;; the same onto counted furniture (a shelf holds 4)
  (:action place-next-to-counted
    :parameters (?o - movable ?x - physical ?s - furniture ?n - count ?m - count)
    :precondition (and (holding ?o) (ontop ?x ?s) (support ?s) (apart ?x) (level ?s ?n) (succ ?n ?m) (room-for ?s ?m))
    :effect (and (ontop ?o ?s) (clear ?o) (handempty) (beside ?o ?x) (beside ?x ?o) (level ?s ?m)
                 (not (level ?s ?n)) (not (holding ?o)) (not (apart ?o)) (not (apart ?x))))

  (:action open
    :parameters (?x - physical ?u - physical)
    :precondition (and (handempty) (openable ?x) (closed ?x) (clear ?x) (guard ?u ?x) (closed ?u))
    :effect (and (opened ?x) (not (closed ?x))))

  (:action close
    :parameters (?x - physical)
    :precondition (and (handempty) (openable ?x) (opened ?x))
    :effect (and (closed ?x) (not (opened ?x))))

  (:action turn-on
    :parameters (?a - physical)
    :precondition (and (handempty) (switchable ?a) (turned-off ?a))
    :effect (and (turned-on ?a) (not (turned-off ?a))))

  (:action turn-off
    :parameters (?a - physical)
    :precondition (and (handempty) (switchable ?a) (turned-on ?a))
    :effect (and (turned-off ?a) (not (turned-on ?a))))

  ;; the held tool wipes s off x (BEHAVIOR's particleRemover with no condition: a rag and dust)
  (:action clean
    :parameters (?x - physical ?t - movable ?s - substance)
    :precondition (and (holding ?t) (removes ?t ?s) (covered ?x ?s))
    :effect (and (not (covered ?x ?s))))

  ;; the same for a substance the tool removes only while soaked with w (a rag and mud: wet)
  (:action clean-soaked
    :parameters (?x - physical ?t - movable ?s - substance ?w - substance)
    :precondition (and (holding ?t) (removes-soaked ?t ?s ?w) (saturated ?t ?w) (covered ?x ?s))
    :effect (and (not (covered ?x ?s))))

  ;; the held tool soaks up s at a source that needs no switch, one that is on, or in a container of s
  (:action soak
    :parameters (?t - movable ?x - physical ?s - substance)
    :precondition (and (holding ?t) (absorbs ?t) (insource ?x ?s) (flows ?x))
    :effect (and (saturated ?t ?s)))

  (:action soak-switched
    :parameters (?t - movable ?x - physical ?s - substance)
    :precondition (and (holding ?t) (absorbs ?t) (insource ?x ?s) (turned-on ?x))
    :effect (and (saturated ?t ?s)))

  (:action soak-in
    :parameters (?t - movable ?x - physical ?s - substance)
    :precondition (and (holding ?t) (absorbs ?t) (contains ?x ?s) (opened ?x))
    :effect (and (saturated ?t ?s)))

  ;; the held open container fills with s at a source (one that needs no switch, or one that is on)
  (:action fill
    :parameters (?c - movable ?x - physical ?s - substance)
    :precondition (and (holding ?c) (container ?c) (opened ?c) (insource ?x ?s) (flows ?x))
    :effect (and (filled ?c ?s) (contains ?c ?s)))

  (:action fill-switched
    :parameters (?c - movable ?x - physical ?s - substance)
    :precondition (and (holding ?c) (container ?c) (opened ?c) (insource ?x ?s) (turned-on ?x))
    :effect (and (filled ?c ?s) (contains ?c ?s)))

  ;; some of what the held open container holds into an open container
  (:action pour
    :parameters (?c - movable ?x - physical ?s - substance)
    :precondition (and (holding ?c) (contains ?c ?s) (opened ?c) (container ?x) (opened ?x))
    :effect (and (contains ?x ?s)))

  ;; all of what fills the held container into one no bigger than it: that one is full too
  (:action pour-full
    :parameters (?c - movable ?x - physical ?s - substance)
    :precondition (and (holding ?c) (filled ?c ?s) (opened ?c) (container ?x) (opened ?x) (pours-full ?c ?x))
    :effect (and (filled ?x ?s) (contains ?x ?s)))

  ;; the held shaker or atomizer (a source of s: BEHAVIOR's particleApplier), or a container of s,
  ;; puts s on x
  (:action apply
    :parameters (?h - movable ?x - physical ?s - substance)
    :precondition (and (holding ?h) (insource ?h ?s))
    :effect (and (covered ?x ?s)))

  (:action apply-poured
    :parameters (?h - movable ?x - physical ?s - substance)
    :precondition (and (holding ?h) (contains ?h ?s) (opened ?h))
    :effect (and (covered ?x ?s)))

  ;; cloth folds and unfolds where it lies (the gripper empty)
  (:action fold
    :parameters (?x - physical)
    :precondition (and (handempty) (foldable ?x))
    :effect (and (folded ?x) (not (unfolded ?x))))

  (:action unfold
    :parameters (?x - physical)
    :precondition (and (handempty) (foldable ?x))
    :effect (and (unfolded ?x) (not (folded ?x))))
  ;; heat: on a stove-like source, directly or in or on a vessel on it
  (:action cook-on
    :parameters (?x - movable ?h - physical)
    :precondition (and (handempty) (cookable ?x) (ontop ?x ?h) (heats-on ?h) (turned-on ?h))
    :effect (and (cooked ?x) (hot ?x) (not (frozen ?x))))

  (:action cook-in-vessel-on
    :parameters (?x - movable ?h - physical ?v - movable)
    :precondition (and (handempty) (cookable ?x) (inside ?x ?v) (ontop ?v ?h) (heats-on ?h) (turned-on ?h))
    :effect (and (cooked ?x) (hot ?x) (not (frozen ?x))))

  (:action cook-on-vessel-on
    :parameters (?x - movable ?h - physical ?v - movable)
    :precondition (and (handempty) (cookable ?x) (ontop ?x ?v) (ontop ?v ?h) (heats-on ?h) (turned-on ?h))
    :effect (and (cooked ?x) (hot ?x) (not (frozen ?x))))

  ;; heat: inside a toaster-like source, or a closed oven-like one, directly or in or on a vessel inside
  (:action cook-in
    :parameters (?x - movable ?h - physical)
    :precondition (and (handempty) (cookable ?x) (inside ?x ?h) (heats-in ?h) (turned-on ?h))
    :effect (and (cooked ?x) (hot ?x) (not (frozen ?x))))

  (:action cook-in-in-vessel
    :parameters (?x - movable ?h - physical ?v - movable)
    :precondition (and (handempty) (cookable ?x) (inside ?x ?v) (inside ?v ?h) (heats-in ?h) (turned-on ?h))
    :effect (and (cooked ?x) (hot ?x) (not (frozen ?x))))

  (:action cook-in-on-vessel
    :parameters (?x - movable ?h - physical ?v - movable)
    :precondition (and (handempty) (cookable ?x) (ontop ?x ?v) (inside ?v ?h) (heats-in ?h) (turned-on ?h))
    :effect (and (cooked ?x) (hot ?x) (not (frozen ?x))))

  (:action cook-shut
    :parameters (?x - movable ?h - physical)
    :precondition (and (handempty) (cookable ?x) (inside ?x ?h) (heats-shut ?h) (turned-on ?h) (closed ?h))
    :effect (and (cooked ?x) (hot ?x) (not (frozen ?x))))

  (:action cook-shut-in-vessel
    :parameters (?x - movable ?h - physical ?v - movable)
    :precondition (and (handempty) (cookable ?x) (inside ?x ?v) (inside ?v ?h) (heats-shut ?h) (turned-on ?h) (closed ?h))
    :effect (and (cooked ?x) (hot ?x) (not (frozen ?x))))

  (:action cook-shut-on-vessel
    :parameters (?x - movable ?h - physical ?v - movable)
    :precondition (and (handempty) (cookable ?x) (ontop ?x ?v) (inside ?v ?h) (heats-shut ?h) (turned-on ?h) (closed ?h))
    :effect (and (cooked ?x) (hot ?x) (not (frozen ?x))))

  ;; cold: inside a cold source (closed where it must be), directly or in or on a vessel inside
  (:action freeze-in
    :parameters (?x - movable ?h - physical)
    :precondition (and (handempty) (freezable ?x) (inside ?x ?h) (cools-in ?h))
    :effect (and (frozen ?x) (not (hot ?x))))

  (:action freeze-in-in-vessel
    :parameters (?x - movable ?h - physical ?v - movable)
    :precondition (and (handempty) (freezable ?x) (inside ?x ?v) (inside ?v ?h) (cools-in ?h))
    :effect (and (frozen ?x) (not (hot ?x))))

  (:action freeze-in-on-vessel
    :parameters (?x - movable ?h - physical ?v - movable)
    :precondition (and (handempty) (freezable ?x) (ontop ?x ?v) (inside ?v ?h) (cools-in ?h))
    :effect (and (frozen ?x) (not (hot ?x))))

  (:action freeze-shut
    :parameters (?x - movable ?h - physical)
    :precondition (and (handempty) (freezable ?x) (inside ?x ?h) (cools-shut ?h) (closed ?h))
    :effect (and (frozen ?x) (not (hot ?x))))

  (:action freeze-shut-in-vessel
    :parameters (?x - movable ?h - physical ?v - movable)
    :precondition (and (handempty) (freezable ?x) (inside ?x ?v) (inside ?v ?h) (cools-shut ?h) (closed ?h))
    :effect (and (frozen ?x) (not (hot ?x))))

  (:action freeze-shut-on-vessel
    :parameters (?x - movable ?h - physical ?v - movable)
    :precondition (and (handempty) (freezable ?x) (ontop ?x ?v) (inside ?v ?h) (cools-shut ?h) (closed ?h))
    :effect (and (frozen ?x) (not (hot ?x))))

  ;; fixing: x leaves the gripper for y and stands on nothing (y holds it); detach takes it back
  (:action attach
    :parameters (?x - movable ?y - physical)
    :precondition (and (holding ?x) (attachable ?x) (attachable ?y))
    :effect (and (attached ?x ?y) (clear ?x) (handempty) (not (holding ?x))))

  (:action detach
    :parameters (?x - movable ?y - physical)
    :precondition (and (handempty) (attached ?x ?y))
    :effect (and (holding ?x) (not (attached ?x ?y)) (not (clear ?x)) (not (handempty))))

  (:action drape
    :parameters (?x - movable ?y - physical)
    :precondition (and (holding ?x) (drapeable ?x))
    :effect (and (draped ?x ?y) (clear ?x) (handempty) (not (holding ?x))))

  (:action overlay
    :parameters (?x - movable ?y - physical)
    :precondition (and (holding ?x) (foldable ?x))
    :effect (and (overlaid ?x ?y) (clear ?x) (handempty) (not (holding ?x))))

  ;; cook what a container holds (BEHAVIOR's substance cooking): s becomes d, which is then real
  (:action cook-filled-on
    :parameters (?c - movable ?h - physical ?s - substance ?d - substance)
    :precondition (and (handempty) (filled ?c ?s) (cooks-into ?s ?d) (ontop ?c ?h) (heats-on ?h) (turned-on ?h))
    :effect (and (filled ?c ?d) (contains ?c ?d) (real ?d) (not (filled ?c ?s)) (not (contains ?c ?s))))

  (:action cook-contents-on
    :parameters (?c - movable ?h - physical ?s - substance ?d - substance)
    :precondition (and (handempty) (contains ?c ?s) (cooks-into ?s ?d) (ontop ?c ?h) (heats-on ?h) (turned-on ?h))
    :effect (and (contains ?c ?d) (real ?d) (not (filled ?c ?s)) (not (contains ?c ?s))))

  (:action cook-filled-in
    :parameters (?c - movable ?h - physical ?s - substance ?d - substance)
    :precondition (and (handempty) (filled ?c ?s) (cooks-into ?s ?d) (inside ?c ?h) (heats-in ?h) (turned-on ?h))
    :effect (and (filled ?c ?d) (contains ?c ?d) (real ?d) (not (filled ?c ?s)) (not (contains ?c ?s))))

  (:action cook-contents-in
    :parameters (?c - movable ?h - physical ?s - substance ?d - substance)
    :precondition (and (handempty) (contains ?c ?s) (cooks-into ?s ?d) (inside ?c ?h) (heats-in ?h) (turned-on ?h))
    :effect (and (contains ?c ?d) (real ?d) (not (filled ?c ?s)) (not (contains ?c ?s))))

  (:action cook-filled-shut
    :parameters (?c - movable ?h - physical ?s - substance ?d - substance)
    :precondition (and (handempty) (filled ?c ?s) (cooks-into ?s ?d) (inside ?c ?h) (heats-shut ?h) (turned-on ?h) (closed ?h))
    :effect (and (filled ?c ?d) (contains ?c ?d) (real ?d) (not (filled ?c ?s)) (not (contains ?c ?s))))

  (:action cook-contents-shut
    :parameters (?c - movable ?h - physical ?s - substance ?d - substance)
    :precondition (and (handempty) (contains ?c ?s) (cooks-into ?s ?d) (inside ?c ?h) (heats-shut ?h) (turned-on ?h) (closed ?h))
    :effect (and (contains ?c ?d) (real ?d) (not (filled ?c ?s)) (not (contains ?c ?s)))))
